"""``regulus reproduce`` with its training runs as Ray tasks.

    python -m regulus.reproduce --ray [ADDRESS] --full --out DIR [reproduce flags...]

1. ``regulus reproduce --plan --json`` lists the jobs (their resolved configs and run
   directories), longest first;
2. every job becomes a Ray task (one CPU), submitted in that order;
3. ``regulus reproduce --resume --out DIR`` then builds the report from the finished runs.
   Every run is seeded on its own, so the report is the one a local run with the same seeds
   writes, byte for byte where it holds data.

A task killed with its worker (a node lost, an out-of-memory kill) is retried by Ray and
continues from the run's last checkpoint. A run is trained in its own directory and the report
reads only finished runs: the ``reproduce --resume`` step continues any run that is not.

**Where the runs live.** On a cluster with a shared filesystem (NFS, Lustre, a mounted
bucket), give ``--out`` on it: tasks write their runs there directly, and a retry on another
node finds the checkpoint. Without one, pass ``--no-shared-fs``: each task trains in the
node's temporary directory and sends its run back to the driver as an archive, which is
unpacked into ``DIR/runs/`` (a retry on another node then starts that run over).

The ``regulus`` command must be on ``PATH`` (``cargo install --path crates/regulus-cli``), or
named by ``--regulus`` or the ``REGULUS`` environment variable; the nodes need only this
Python package.
"""
from __future__ import annotations

import argparse
import hashlib
import io
import json
import os
import shutil
import subprocess
import sys
import tarfile
import tempfile
import time
from typing import Optional

__all__ = ["main", "plan", "run_jobs", "train_job"]


def _regulus(explicit: Optional[str]) -> str:
    path = explicit or os.environ.get("REGULUS") or shutil.which("regulus")
    if not path:
        raise SystemExit("error: the `regulus` command was not found: install it with "
                         "`cargo install --path crates/regulus-cli`, or give --regulus PATH (or set REGULUS)")
    return path


def plan(regulus: str, out: str, flags: list) -> dict:
    """The job list of ``regulus reproduce --plan --json`` with ``flags`` (scale, studies,
    seed)."""
    done = subprocess.run([regulus, "reproduce", "--plan", "--json", "--out", out, *flags],
                          capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"error: `regulus reproduce --plan --json` failed:\n{done.stderr.strip()}")
    return json.loads(done.stdout)


def _read(path: str) -> Optional[str]:
    try:
        with open(path) as f:
            return f.read()
    except FileNotFoundError:
        return None


def train_job(job: dict, run_dir: str) -> dict:
    """Trains one job of the plan into ``run_dir``, continuing the run there when it holds a
    checkpoint of the same config (what a retried task finds), starting over otherwise."""
    from . import train

    if os.path.exists(os.path.join(run_dir, "checkpoint.bin")):
        existing = _read(os.path.join(run_dir, "config.toml"))
        if existing != job["config"]:
            raise RuntimeError(f"{run_dir} holds a run with another config (another scale or preset); "
                               "reproduce into a new --out directory")
        summary = train("", "", run_dir, resume=True, eval_episodes=0)
    else:
        if os.path.exists(run_dir):
            # A run stopped before its first checkpoint holds nothing worth keeping.
            shutil.rmtree(run_dir)
        summary = train(job["env"], job["agent"], run_dir, config=job["config"], eval_episodes=0)
    if summary["interrupted"]:
        raise RuntimeError(f"the run in {run_dir} was interrupted")
    return summary


def _archive(run_dir: str) -> bytes:
    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w:gz") as tar:
        for name in sorted(os.listdir(run_dir)):
            if name != ".lock":
                tar.add(os.path.join(run_dir, name), arcname=name)
    return buffer.getvalue()


def _unpack(archive: bytes, run_dir: str) -> None:
    """Unpacks a run beside ``run_dir`` and renames it into place, so a half-written run is
    never where the report looks."""
    parent = os.path.dirname(run_dir)
    staging = tempfile.mkdtemp(prefix=".unpacking-", dir=parent)
    try:
        with tarfile.open(fileobj=io.BytesIO(archive), mode="r:gz") as tar:
            tar.extractall(staging, filter="data")
        if os.path.exists(run_dir):
            shutil.rmtree(run_dir)
        os.rename(staging, run_dir)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise


def _task(job: dict, shared: bool, out: str) -> dict:
    if shared:
        return {"summary": train_job(job, job["run_dir"]), "archive": None}
    # The node's own copy, keyed by the output directory, so that a retry on this node
    # continues from its checkpoint.
    key = hashlib.sha256(os.path.abspath(out).encode()).hexdigest()[:16]
    run_dir = os.path.join(tempfile.gettempdir(), "regulus-ray-runs", key, job["name"])
    os.makedirs(os.path.dirname(run_dir), exist_ok=True)
    summary = train_job(job, run_dir)
    archive = _archive(run_dir)
    shutil.rmtree(run_dir, ignore_errors=True)
    return {"summary": summary, "archive": archive}


def run_jobs(jobs: list, out: str, shared: bool = True, max_retries: int = 3, log=print) -> list:
    """Runs ``jobs`` (a plan's) as Ray tasks, one CPU each, in the plan's order (longest
    first); Ray must be initialized. Returns, once every run is in ``out/runs``, each job's
    training summary (``start_step`` > 0 where a retried task continued a checkpoint)."""
    import ray

    remote = ray.remote(num_cpus=1, max_retries=max_retries)(_task)
    os.makedirs(os.path.join(out, "runs"), exist_ok=True)
    pending = {remote.remote(job, shared, out): i for i, job in enumerate(jobs)}
    summaries = [None] * len(jobs)
    started, done = time.monotonic(), 0
    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1)
        i = pending.pop(ready[0])
        result = ray.get(ready[0])
        if result["archive"] is not None:
            _unpack(result["archive"], jobs[i]["run_dir"])
        summaries[i] = result["summary"]
        done += 1
        continued = result["summary"]["start_step"]
        note = f" (continued from step {continued})" if continued else ""
        log(f"[{time.monotonic() - started:6.0f} s] {done}/{len(jobs)} {jobs[i]['name']}{note}")
    return summaries


def main(argv: Optional[list] = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m regulus.reproduce",
        description="regulus reproduce with the training runs as Ray tasks; other flags "
                    "(--quick, --full, --smoke, --only, --seed) go to `regulus reproduce`.")
    parser.add_argument("--ray", nargs="?", const="", metavar="ADDRESS", required=True,
                        help="the Ray cluster (`auto`, or HEAD:PORT); alone, a local Ray on this machine's cores")
    parser.add_argument("--out", required=True, help="the output directory (on the shared filesystem, if any)")
    parser.add_argument("--no-shared-fs", action="store_true",
                        help="the nodes share no filesystem: runs come back to the driver as archives")
    parser.add_argument("--regulus", help="the regulus command [default: $REGULUS, else regulus on PATH]")
    parser.add_argument("--num-cpus", type=int, help="with a local Ray, the CPUs it may use")
    args, flags = parser.parse_known_args(argv)
    for bad in ("--resume", "--plan", "--json", "--jobs"):
        if bad in flags:
            parser.error(f"{bad} is for `regulus reproduce` itself; python -m regulus.reproduce sets what it needs")
    regulus = _regulus(args.regulus)
    out = os.path.abspath(args.out)
    the_plan = plan(regulus, out, flags)
    import ray

    if args.ray:
        ray.init(address=args.ray, log_to_driver=False)
    else:
        ray.init(num_cpus=args.num_cpus, include_dashboard=False, log_to_driver=False)
    try:
        print(f"submitting {len(the_plan['jobs'])} jobs to Ray ({ray.cluster_resources().get('CPU', 0):.0f} CPUs)",
              file=sys.stderr)
        run_jobs(the_plan["jobs"], out, shared=not args.no_shared_fs,
                 log=lambda line: print(line, file=sys.stderr))
    finally:
        ray.shutdown()
    # The report, from the runs now in place (and any run not finished is continued).
    return subprocess.run([regulus, "reproduce", "--resume", "--out", out, *flags]).returncode


if __name__ == "__main__":
    sys.exit(main())
