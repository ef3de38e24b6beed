"""regulus as an Optuna objective: every evaluation is a ``trial.report``, a pruner's verdict
stops the Rust training at once, and each trial trains into a run directory of its own, so
that several processes can share one study through ``JournalStorage``.

>>> import optuna, regulus.optuna
>>> objective = regulus.optuna.objective(
...     "Pendulum-v1", "td3", "sweeps/pendulum", steps=20_000,
...     space=lambda t: {"td3.learning_rate": t.suggest_float("lr", 1e-4, 3e-3, log=True)})
>>> study = optuna.create_study(direction="maximize", pruner=optuna.pruners.MedianPruner())
>>> study.optimize(objective, n_trials=20)

For a sweep over several processes or machines, give every process the same study:
``optuna.create_study(study_name="pendulum", load_if_exists=True,
storage=optuna.storages.JournalStorage(optuna.storages.journal.JournalFileBackend("sweep.log")))``.
"""
from __future__ import annotations

import os
from typing import Callable, Optional

from . import train as _train

__all__ = ["objective"]


def objective(env_id: str, agent: str, out: str, *, space: Callable, steps: Optional[int] = None,
              seed: int = 0, config: Optional[str] = None, set: Optional[dict] = None,
              value: str = "last") -> Callable:
    """An Optuna objective that trains ``agent`` on ``env_id`` with the overrides
    ``space(trial)`` returns (a dict of ``--set`` keys, over ``set`` and the preset, as
    :func:`regulus.train` takes them) into ``out/<study>/trial-<number>``.

    It reports each evaluation's mean return at its env step, stops the training when
    ``trial.should_prune()`` says so (raising ``optuna.TrialPruned``), and returns the last
    evaluation's mean return (``value="best"``: the best one)."""
    import optuna

    if value not in ("last", "best"):
        raise ValueError(f"value must be 'last' or 'best', not {value!r}")

    def run(trial: "optuna.Trial") -> float:
        overrides = dict(set or {})
        chosen = space(trial)
        if not isinstance(chosen, dict):
            raise TypeError(f"space(trial) must return a dict of settings, not {type(chosen).__name__}")
        overrides.update(chosen)
        run_dir = os.path.join(out, trial.study.study_name, f"trial-{trial.number}")
        evaluations = []
        pruned = []

        def report(progress: dict):
            if progress["event"] != "evaluation":
                return None
            mean = progress["evaluation"]["mean_return"]
            evaluations.append(mean)
            trial.report(mean, progress["step"])
            if trial.should_prune():
                pruned.append(progress["step"])
                return False
            return None

        _train(env_id, agent, run_dir, steps=steps, seed=seed, config=config, set=overrides, callback=report,
               eval_episodes=0)
        trial.set_user_attr("run_dir", run_dir)
        if pruned:
            raise optuna.TrialPruned(f"pruned at step {pruned[0]}")
        if not evaluations:
            raise ValueError("the run evaluated never, so there is nothing to optimize: "
                             "set loop.eval_every above 0 and below the run's steps")
        return evaluations[-1] if value == "last" else max(evaluations)

    return run
