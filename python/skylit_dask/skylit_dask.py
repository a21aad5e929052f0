"""Runs the jobs of a `skylit tiles plan` on a Dask cluster.

A thin driver: Dask's scheduler places the jobs, retries them, and moves
them off workers that die; each job is one `skylit tiles run DIR --job K`
process on a worker, which writes only its own files in DIR (shared
storage: every worker sees DIR and the inputs under the paths of
plan.json). What is done is what is on disk: at start the driver asks
`skylit tiles finish DIR --missing` and submits only those jobs, so a
driver killed and started again does not redo finished jobs. When every
job is done it runs `skylit tiles finish DIR`.

    python skylit_dask.py --scheduler tcp://HOST:8786 DIR [--skylit PATH]

Exit status: 0 when the tileset is written, 1 when a job failed after its
retries (each failure is printed with the job's own report: the tile, its
objects, the error), 2 on a usage error.
"""

import argparse
import ctypes
import json
import signal
import subprocess
import sys
import time


def _die_with_parent():
    """In the job's process: end when the worker that started it dies
    (Linux prctl PR_SET_PDEATHSIG), so a killed worker leaves no job
    writing behind it."""
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)
    except OSError:
        pass


class JobFailed(RuntimeError):
    """A `skylit tiles run` that exited non-zero; its message is the job's
    own report (standard error)."""


def run_job(skylit, directory, job):
    """Runs one job on a worker; raises JobFailed with its report."""
    started = time.monotonic()
    done = subprocess.run(
        [skylit, "tiles", "run", directory, "--job", str(job), "--quiet"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_die_with_parent,
    )
    if done.returncode != 0:
        raise JobFailed(f"job {job} exited {done.returncode}:\n{done.stderr.strip()}")
    return {"job": job, "seconds": time.monotonic() - started}


def missing_jobs(skylit, directory):
    """The jobs not done, as skylit reads the folder."""
    out = subprocess.run(
        [skylit, "tiles", "finish", directory, "--missing"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        check=False,
    )
    if out.returncode != 0:
        raise SystemExit(f"skylit tiles finish --missing: {out.stderr.strip()}")
    return [int(line) for line in out.stdout.split()]


def plan_facts(directory):
    """The plan's job count and hash (for the tasks' keys)."""
    with open(f"{directory}/plan.json", "rb") as f:
        plan = json.load(f)
    return plan["jobs"], plan["hash"]


def main(argv=None):
    from distributed import Client, as_completed

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("directory", help="the tileset folder of `skylit tiles plan`")
    p.add_argument("--scheduler", required=True, help="address, e.g. tcp://127.0.0.1:8786")
    p.add_argument("--skylit", default="skylit", help="the skylit binary on the workers")
    p.add_argument("--retries", type=int, default=2, help="tries after a failed one")
    p.add_argument("--no-finish", action="store_true", help="do not run tiles finish")
    a = p.parse_args(argv)

    jobs, plan_hash = plan_facts(a.directory)
    todo = missing_jobs(a.skylit, a.directory)
    print(f"{jobs} jobs, {jobs - len(todo)} done, submitting {len(todo)}", flush=True)
    failed = []
    if todo:
        client = Client(a.scheduler)
        futures = {
            client.submit(
                run_job,
                a.skylit,
                a.directory,
                k,
                # one key per job of this plan: a driver started again while
                # its predecessor's task still runs joins that task
                key=f"skylit-{plan_hash}-job-{k}",
                retries=a.retries,
                pure=False,
            ): k
            for k in todo
        }
        finished = jobs - len(todo)
        for future in as_completed(futures):
            k = futures[future]
            if future.status == "finished":
                finished += 1
                r = future.result()
                print(f"done {finished}/{jobs}: job {k} ({r['seconds']:.1f} s)", flush=True)
            else:
                failed.append(k)
                print(f"failed: {future.exception()}", flush=True)
        client.close()
    if failed:
        print(f"{len(failed)} jobs failed: {' '.join(map(str, sorted(failed)))}", flush=True)
        return 1
    if a.no_finish:
        return 0
    out = subprocess.run([a.skylit, "tiles", "finish", a.directory], text=True)
    return 0 if out.returncode == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
