"""regulus on a real local Ray cluster: a Tune sweep with ASHA, a trial restored from its
checkpoint after a failure, and ``python -m regulus.reproduce --ray`` against a local
reproduction, with a worker killed mid-run.

Marked ``ray``: ``pytest -m "not ray"`` leaves them out. They are skipped when Ray is not
installed, except where REGULUS_REQUIRE_RAY=1 (as ``.ci/run`` sets). The reproduction tests
need the ``regulus`` command: ``REGULUS=target/debug/regulus`` or on ``PATH``.
"""
import filecmp
import os
import shutil
import signal
import subprocess
import sys
import threading
import time

import pytest

if os.environ.get("REGULUS_REQUIRE_RAY") == "1":
    import ray  # noqa: F401  (CI: a missing Ray is an error, not a skip)
else:
    pytest.importorskip("ray")

import ray  # noqa: E402
from ray import tune  # noqa: E402
from ray.tune.schedulers import ASHAScheduler  # noqa: E402

import regulus.reproduce  # noqa: E402
import regulus.tune  # noqa: E402

pytestmark = pytest.mark.ray

RUN_FILES = ("checkpoint.bin", "config.toml", "episodes.csv", "updates.csv", "evaluations.csv")
TINY = {"env": "Pendulum-v1", "agent": "td3", "steps": 2000, "loop.eval_every": 400,
        "loop.eval_episodes": 1, "loop.learning_starts": 200, "td3.hidden": [16, 16]}


@pytest.fixture(scope="module")
def cluster():
    context = ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    # The test module's functions go to the workers by value (they cannot import it).
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    yield context.address_info["address"]
    ray.shutdown()


def _fit(trainable, space, tmp_path, name, **tune_config):
    tuner = tune.Tuner(trainable, param_space=space,
                       tune_config=tune.TuneConfig(metric="eval/mean_reward", mode="max", **tune_config),
                       run_config=tune.RunConfig(storage_path=str(tmp_path), name=name, verbose=0,
                                                 failure_config=tune.FailureConfig(max_failures=1)))
    return tuner.fit()


def test_a_sweep_with_asha_stops_some_trials_early_and_reports_sb3_metrics(cluster, tmp_path):
    space = dict(TINY, **{"td3.learning_rate": tune.grid_search([1e-5, 3e-4, 1e-3, 3e-3])})
    asha = ASHAScheduler(time_attr="time/total_timesteps", max_t=2000, grace_period=800, reduction_factor=2)
    results = _fit(regulus.tune.trainable, space, tmp_path, "asha", scheduler=asha)
    assert not results.errors, results.errors
    steps = sorted(r.metrics["time/total_timesteps"] for r in results)
    assert len(steps) == 4
    assert steps[0] < 2000, f"ASHA stopped no trial: {steps}"
    assert steps[-1] == 2000, f"no trial ran to the end: {steps}"
    for r in results:
        m = r.metrics
        assert m["eval/mean_reward"] < 0 and m["eval/mean_ep_length"] == 200
        assert m["time/fps"] > 0 and "train/mean_q" in m and "train/critic_loss" in m
        # The checkpoint is the run directory at the report's step.
        with r.checkpoint.as_directory() as saved:
            evaluations = open(os.path.join(saved, "evaluations.csv")).read().split()
            assert int(evaluations[-1].split(",")[0]) == m["time/total_timesteps"]
            assert os.path.exists(os.path.join(saved, "checkpoint.bin"))
        # A stopped trial's training went no further than the report that stopped it.
        trained = os.path.join(r.path, "run", "evaluations.csv")
        if m["time/total_timesteps"] < 2000 and os.path.exists(trained):
            last = int(open(trained).read().split()[-1].split(",")[0])
            assert last == m["time/total_timesteps"], f"trained on to step {last}"


def _fails_once(config):
    """The trainable, failing right after its second report on the first try."""
    marker = config.pop("marker")
    if not os.path.exists(marker):
        original = tune.report
        count = [0]

        def report(metrics, checkpoint=None):
            original(metrics, checkpoint=checkpoint)
            count[0] += 1
            if count[0] == 2:
                open(marker, "w").close()
                raise RuntimeError("an injected failure after the second report")

        tune.report = report
        try:
            regulus.tune.train_function(config)
        finally:
            tune.report = original
    else:
        regulus.tune.train_function(config)


def test_a_trial_restored_from_its_checkpoint_continues_bit_exactly(cluster, tmp_path):
    straight = _fit(regulus.tune.trainable, dict(TINY), tmp_path, "straight")
    flaky = _fit(_fails_once, dict(TINY, marker=str(tmp_path / "failed-once")), tmp_path, "flaky")
    assert (tmp_path / "failed-once").exists(), "the failure was not injected"
    assert not straight.errors and not flaky.errors, (straight.errors, flaky.errors)
    a, b = straight[0], flaky[0]
    assert a.metrics["time/total_timesteps"] == b.metrics["time/total_timesteps"] == 2000
    with a.checkpoint.as_directory() as x, b.checkpoint.as_directory() as y:
        for f in RUN_FILES:
            assert filecmp.cmp(os.path.join(x, f), os.path.join(y, f), shallow=False), f"{f} differs"
    assert a.metrics["eval/mean_reward"] == b.metrics["eval/mean_reward"]


def _regulus():
    path = os.environ.get("REGULUS") or shutil.which("regulus")
    if not path:
        pytest.skip("the regulus command is needed: set REGULUS=target/debug/regulus")
    return os.path.abspath(path)


def _assert_same_reproduction(a, b):
    for f in ("REPORT.md", "summary.json"):
        assert filecmp.cmp(a / f, b / f, shallow=False), f"{f} differs"
    for f in sorted(os.listdir(a / "data")):
        assert filecmp.cmp(a / "data" / f, b / "data" / f, shallow=False), f"data/{f} differs"
    runs = sorted(os.listdir(a / "runs"))
    assert runs == sorted(os.listdir(b / "runs"))
    for run in runs:
        for f in RUN_FILES:
            assert filecmp.cmp(a / "runs" / run / f, b / "runs" / run / f, shallow=False), f"{run}/{f} differs"


def _flock_holders():
    """inode → PID of every flock held on this machine."""
    holders = {}
    with open("/proc/locks") as f:
        for line in f:
            fields = line.split()
            if len(fields) > 5 and fields[1] == "FLOCK":
                holders[int(fields[5].split(":")[-1])] = int(fields[4])
    return holders


def _reproduce_on_ray(address, out, flags, watch=None):
    command = [sys.executable, "-m", "regulus.reproduce", "--ray", address, "--out", str(out), *flags]
    process = subprocess.Popen(command, env=dict(os.environ, REGULUS=_regulus()),
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    watcher = None
    if watch is not None:
        watcher = threading.Thread(target=watch, daemon=True)
        watcher.start()
    output, _ = process.communicate(timeout=900)
    assert process.returncode == 0, output
    return output


@pytest.mark.parametrize("shared", [True, False], ids=["shared-fs", "archives"])
def test_reproduce_on_ray_writes_the_local_report(cluster, tmp_path, shared):
    local = tmp_path / "local"
    subprocess.run([_regulus(), "reproduce", "--smoke", "--out", str(local)], check=True, capture_output=True)
    flags = ["--smoke"] + ([] if shared else ["--no-shared-fs"])
    _reproduce_on_ray(cluster, tmp_path / "ray", flags)
    _assert_same_reproduction(local, tmp_path / "ray")


def _ray_worker(pid):
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            return f.read().startswith(b"ray::")
    except FileNotFoundError:
        return False


def _killer(runs, ready, killed):
    """A watcher that kills, once, the Ray worker training the first run under ``runs``
    for which ``ready(run)`` holds: the process holding the run's lock (an flock, listed in
    /proc/locks by inode)."""
    def watch():
        deadline = time.monotonic() + 600
        while time.monotonic() < deadline:
            holders = _flock_holders()
            for run in sorted(runs.iterdir()) if runs.exists() else []:
                try:
                    pid = holders.get(os.stat(run / ".lock").st_ino)
                except FileNotFoundError:
                    continue
                if pid is not None and _ray_worker(pid) and ready(run):
                    os.kill(pid, signal.SIGKILL)
                    killed.update(run=run.name, pid=pid)
                    return
            time.sleep(0.05)
    return watch


def _rows(path):
    try:
        return path.read_text().count("\n") - 1
    except FileNotFoundError:
        return 0


def test_a_worker_killed_mid_run_is_retried_and_the_report_is_the_local_one(cluster, tmp_path):
    # Runs of 30k steps, long enough to be killed in the middle.
    flags = ["--quick", "--only", "stability"]
    local = tmp_path / "local"
    subprocess.run([_regulus(), "reproduce", *flags, "--out", str(local)], check=True, capture_output=True)
    out, killed = tmp_path / "ray", {}
    mid_run = lambda run: _rows(run / "episodes.csv") >= 5  # noqa: E731
    _reproduce_on_ray(cluster, out, flags, watch=_killer(out / "runs", mid_run, killed))
    assert killed, "no worker was killed"
    # The lock file names the last process that trained the run: the retry's.
    finisher = int((out / "runs" / killed["run"] / ".lock").read_text().strip())
    assert finisher != killed["pid"], "the killed run was not retried by another worker"
    _assert_same_reproduction(local, out)


def test_a_killed_task_continues_from_the_runs_last_checkpoint(cluster, tmp_path):
    import regulus

    config = ("env = \"Pendulum-v1\"\nagent = \"td3\"\nseed = 4\n[loop]\ntotal_steps = 12000\n"
              "learning_starts = 500\neval_every = 2000\neval_episodes = 1\ncheckpoint_every = 2000\n"
              "[td3]\nhidden = [16, 16]\n")
    straight = tmp_path / "straight"
    regulus.train("", "", str(straight), config=config)
    job = {"name": "pendulum.td3", "env": "Pendulum-v1", "agent": "td3",
           "config": open(straight / "config.toml").read(), "run_dir": str(tmp_path / "ray" / "runs" / "pendulum.td3")}
    killed = {}
    # Killed once it has a checkpoint: the retry continues from it (a restart would remove it).
    checkpointed = lambda run: (run / "checkpoint.bin").exists() and _rows(run / "episodes.csv") >= 15  # noqa: E731
    watcher = threading.Thread(target=_killer(tmp_path / "ray" / "runs", checkpointed, killed), daemon=True)
    watcher.start()
    summaries = regulus.reproduce.run_jobs([job], str(tmp_path / "ray"), log=lambda line: None)
    assert killed, "no worker was killed"
    assert summaries[0]["start_step"] >= 2000, f"the retry started over: {summaries[0]}"
    for f in RUN_FILES:
        assert filecmp.cmp(straight / f, tmp_path / "ray" / "runs" / "pendulum.td3" / f, shallow=False), f


def test_a_trial_takes_one_cpu_unless_its_config_asks_for_more():
    assert regulus.tune._resources({}) == {"cpu": 1}
    assert regulus.tune._resources({"threads": 2}) == {"cpu": 2}
    for bad in (0, -1, 1.5, "2"):
        with pytest.raises(ValueError, match="threads"):
            regulus.tune._resources({"threads": bad})
    with pytest.raises(ValueError, match="'agent'"):
        regulus.tune._split({"env": "Pendulum-v1"})
    # Every other key is a --set override; the trainable checkpoints at every evaluation and
    # splits its products over the CPUs it reserved.
    assert regulus.tune._split({"env": "e", "agent": "a", "seed": 1, "td3.batch_size": 64}) == {
        "td3.batch_size": 64, "loop.checkpoint_at_eval": True, "loop.threads": 1}
    assert regulus.tune._split({"env": "e", "agent": "a", "threads": 2})["loop.threads"] == 2
