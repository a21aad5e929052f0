# skylit tiles on Argo Workflows: the plan, one pod per job (withSequence,
# retried by retryStrategy), then the finish; every step mounts the same
# volume (ReadWriteMany) with the inputs and the tileset folder.
#
#   render {{NAME}} {{IMAGE}} {{CLAIM}} {{DIR}} {{INPUTS}} {{JOBS}} {{PARALLELISM}},
#   argo submit -
# {{JOBS}} is what `skylit tiles plan` printed for the same inputs and
# options (the plan is deterministic: the step below writes the same plan).
apiVersion: argoproj.io/v1alpha1
kind: Workflow
metadata:
  generateName: "{{NAME}}-"
spec:
  entrypoint: tiles
  parallelism: {{PARALLELISM}}
  volumes:
    - name: shared
      persistentVolumeClaim:
        claimName: "{{CLAIM}}"
  templates:
    - name: tiles
      steps:
        - - name: plan
            template: plan
        - - name: job
            template: job
            arguments:
              parameters:
                - name: k
                  value: "{{item}}"
            withSequence:
              count: "{{JOBS}}"
        - - name: finish
            template: finish
    - name: plan
      container:
        image: "{{IMAGE}}"
        command: ["sh", "-c", "skylit tiles plan {{INPUTS}} -o {{DIR}} --quiet"]
        volumeMounts:
          - name: shared
            mountPath: /data
    - name: job
      inputs:
        parameters:
          - name: k
      retryStrategy:
        limit: "2"
      container:
        image: "{{IMAGE}}"
        command: ["skylit", "tiles", "run", "{{DIR}}", "--job", "{{inputs.parameters.k}}", "--quiet"]
        volumeMounts:
          - name: shared
            mountPath: /data
    - name: finish
      container:
        image: "{{IMAGE}}"
        command: ["skylit", "tiles", "finish", "{{DIR}}"]
        volumeMounts:
          - name: shared
            mountPath: /data
