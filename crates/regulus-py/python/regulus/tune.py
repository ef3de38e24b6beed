"""regulus as a Ray Tune workload: a function trainable that trains through the Rust trainer
and reports every evaluation with Stable-Baselines3's metric names.

>>> from ray import tune
>>> import regulus.tune
>>> tuner = tune.Tuner(
...     regulus.tune.trainable,
...     param_space={"env": "Pendulum-v1", "agent": "td3", "steps": 20_000,
...                  "seed": tune.grid_search([0, 1, 2]),
...                  "td3.learning_rate": tune.grid_search([3e-4, 1e-3])},
...     tune_config=tune.TuneConfig(metric="eval/mean_reward", mode="max"))
>>> results = tuner.fit()

The ``config`` dict holds ``env`` and ``agent``, optionally ``seed``, ``steps``, ``config``
(TOML text replacing the preset), ``threads`` (CPUs reserved per trial, see
:data:`trainable`, over which the trial's large matrix products are split: ``loop.threads``),
and any ``--set`` key of ``regulus train``, dotted
(``"td3.learning_rate"``) or nested (``{"td3": {"learning_rate": ...}}``).

Each evaluation (``loop.eval_every``) is a Tune report carrying the run directory as its
checkpoint, taken at that very step (the trainable sets ``loop.checkpoint_at_eval``): a trial
restored from it (PBT, a restarted node) continues bit-exactly, and a scheduler's stop (ASHA,
median stopping) ends the Rust training at that report with its checkpoint written.
"""
from __future__ import annotations

import math as _math
import os as _os
import shutil as _shutil

from . import train as _train

__all__ = ["trainable", "train_function", "metrics", "RESERVED_KEYS"]

#: The keys of a trial's config that are not ``--set`` overrides.
RESERVED_KEYS = ("env", "agent", "seed", "steps", "config", "threads")


def metrics(progress: dict, fps: float) -> dict:
    """A progress dict (see :func:`regulus.train`) as the metrics of a report, under
    Stable-Baselines3's names."""
    out = {
        "time/total_timesteps": progress["step"],
        "time/episodes": progress["episodes"],
        "time/fps": fps,
        "rollout/last_episode_return": progress["episode_return"],
    }
    evaluation = progress.get("evaluation")
    if evaluation is not None:
        out["eval/mean_reward"] = evaluation["mean_return"]
        out["eval/std_reward"] = evaluation["std_return"]
        out["eval/mean_ep_length"] = evaluation["mean_length"]
        if evaluation["success_rate"] is not None:
            out["eval/success_rate"] = evaluation["success_rate"]
    update = progress.get("update")
    if update is not None:
        for key, name in (("mean_q", "train/mean_q"), ("loss", "train/critic_loss"),
                          ("actor_loss", "train/actor_loss"), ("grad_norm", "train/grad_norm")):
            value = update[key]
            if value is not None and _math.isfinite(value):
                out[name] = value
        out["train/n_updates"] = update["updates"]
    return out


def _split(config: dict):
    missing = [k for k in ("env", "agent") if k not in config]
    if missing:
        raise ValueError(f"the trial config needs {' and '.join(repr(k) for k in missing)} "
                         "(e.g. {'env': 'Pendulum-v1', 'agent': 'td3'})")
    overrides = {k: v for k, v in config.items() if k not in RESERVED_KEYS}
    overrides.setdefault("loop.checkpoint_at_eval", True)
    # The CPUs a trial reserves split its large products (the same bits for any count).
    overrides.setdefault("loop.threads", config.get("threads", 1))
    return overrides


def _restore(checkpoint, run_dir: str) -> None:
    """Replaces ``run_dir`` with the files of a Tune checkpoint."""
    if _os.path.exists(run_dir):
        _shutil.rmtree(run_dir)
    with checkpoint.as_directory() as saved:
        _shutil.copytree(saved, run_dir)


def train_function(config: dict) -> None:
    """The function trainable (use :data:`trainable`, which also declares its resources)."""
    from ray import tune

    overrides = _split(config)
    run_dir = _os.path.join(tune.get_context().get_trial_dir(), "run")
    checkpoint = tune.get_checkpoint()
    if checkpoint is not None:
        _restore(checkpoint, run_dir)
    elif _os.path.exists(run_dir):
        # A trial restarted without a checkpoint (it failed before its first evaluation)
        # starts again.
        _shutil.rmtree(run_dir)
    last = {"step": None, "seconds": 0.0, "reports": 0}

    def report(progress: dict):
        if progress["event"] != "evaluation":
            return None
        # The rate over the steps since the last report, not since the start.
        if last["step"] is None:
            steps, seconds = progress["step"] - progress["start_step"], progress["seconds"]
        else:
            steps, seconds = progress["step"] - last["step"], progress["seconds"] - last["seconds"]
        last["step"], last["seconds"] = progress["step"], progress["seconds"]
        fps = steps / seconds if seconds > 0 else 0.0
        attach = None
        if progress["checkpoint_step"] == progress["step"]:
            attach = tune.Checkpoint.from_directory(run_dir)
        # A stop decided by the scheduler surfaces here as SystemExit, which stops the Rust
        # loop at this report (its final checkpoint written) and is raised again after.
        last["reports"] += 1
        tune.report(metrics(progress, fps), checkpoint=attach)
        return None

    if checkpoint is not None:
        _train("", "", run_dir, steps=config.get("steps"), resume=True, callback=report, eval_episodes=0)
    else:
        _train(config["env"], config["agent"], run_dir, steps=config.get("steps"), seed=config.get("seed"),
               config=config.get("config"), set=overrides, callback=report, eval_episodes=0)
        if last["reports"] == 0:
            raise ValueError("the trial's run evaluated never, so it reported nothing to Tune: "
                             "set loop.eval_every above 0 and below the run's steps")


def _resources(config: dict) -> dict:
    threads = config.get("threads", 1)
    if not isinstance(threads, int) or threads < 1:
        raise ValueError(f"threads must be a positive whole number of CPUs, not {threads!r}")
    return {"cpu": threads}


def __getattr__(name: str):
    # Built on first use, so that `import regulus.tune` works without Ray installed.
    if name == "trainable":
        from ray import tune
        wrapped = tune.with_resources(train_function, _resources)
        globals()["trainable"] = wrapped
        return wrapped
    raise AttributeError(f"module 'regulus.tune' has no attribute {name!r}")
