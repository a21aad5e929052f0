# skylit tiles on Kubernetes: one Indexed Job whose completions are the
# plan's jobs. Each pod runs `skylit tiles run DIR`, which takes its job
# from JOB_COMPLETION_INDEX; a failed index is retried on its own
# (backoffLimitPerIndex) and does not stop the others. Every pod mounts the
# same volume (ReadWriteMany: NFS, CephFS, a mounted bucket) holding the
# inputs where plan.json names them and the tileset folder.
#
#   skylit tiles plan /data/city/*.gml -o /data/tiles   # prints "N jobs"
#   render {{NAME}} {{IMAGE}} {{CLAIM}} {{DIR}} {{JOBS}} {{PARALLELISM}},
#   kubectl apply -f -, wait for the Job, then
#   skylit tiles finish /data/tiles
apiVersion: batch/v1
kind: Job
metadata:
  name: "{{NAME}}"
  labels:
    app.kubernetes.io/name: skylit-tiles
spec:
  completionMode: Indexed
  completions: {{JOBS}}
  parallelism: {{PARALLELISM}}
  backoffLimitPerIndex: 2
  maxFailedIndexes: {{JOBS}}
  template:
    metadata:
      labels:
        app.kubernetes.io/name: skylit-tiles
    spec:
      restartPolicy: Never
      containers:
        - name: skylit
          image: "{{IMAGE}}"
          command: ["skylit", "tiles", "run", "{{DIR}}", "--quiet"]
          resources:
            requests:
              cpu: "2"
              memory: 2Gi
            limits:
              memory: 4Gi
          volumeMounts:
            - name: shared
              mountPath: /data
      volumes:
        - name: shared
          persistentVolumeClaim:
            claimName: "{{CLAIM}}"
