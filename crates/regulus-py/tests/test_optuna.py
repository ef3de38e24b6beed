"""regulus.optuna: each evaluation reported to the trial, a pruned trial's training stopped
at the pruning step, and a study shared by two processes through JournalStorage.

Skipped when Optuna is not installed, except where REGULUS_REQUIRE_RAY=1 (as ``.ci/run`` sets,
with Ray and Optuna in its venv).
"""
import os
import subprocess
import sys
import textwrap

import pytest

if os.environ.get("REGULUS_REQUIRE_RAY") == "1":
    import optuna  # noqa: F401  (CI: a missing Optuna is an error, not a skip)
else:
    pytest.importorskip("optuna")

import optuna  # noqa: E402

import regulus.optuna  # noqa: E402

SETTINGS = {"loop.eval_every": 400, "loop.eval_episodes": 1, "loop.learning_starts": 200, "td3.hidden": [16, 16]}


def _space(trial):
    return {"td3.learning_rate": trial.suggest_float("lr", 1e-5, 3e-3, log=True)}


def test_evaluations_are_reported_and_the_value_is_the_last_one(tmp_path):
    objective = regulus.optuna.objective("Pendulum-v1", "td3", str(tmp_path), space=_space, steps=2000,
                                         set=SETTINGS)
    study = optuna.create_study(study_name="plain", direction="maximize")
    study.optimize(objective, n_trials=1)
    trial = study.trials[0]
    assert trial.state == optuna.trial.TrialState.COMPLETE
    assert sorted(trial.intermediate_values) == [400, 800, 1200, 1600, 2000]
    assert trial.value == trial.intermediate_values[2000]
    evaluations = open(os.path.join(trial.user_attrs["run_dir"], "evaluations.csv")).read().split()[1:]
    assert [float(row.split(",")[1]) for row in evaluations] == [trial.intermediate_values[s] for s in
                                                                   (400, 800, 1200, 1600, 2000)]


class _PruneAfter(optuna.pruners.BasePruner):
    """Prunes every trial at its first report at or after ``step``."""

    def __init__(self, step):
        self.step = step

    def prune(self, study, trial):
        return trial.last_step is not None and trial.last_step >= self.step


def test_a_pruned_trial_stops_training_at_the_pruning_step(tmp_path):
    objective = regulus.optuna.objective("Pendulum-v1", "td3", str(tmp_path), space=_space, steps=2000,
                                         set=SETTINGS)
    study = optuna.create_study(study_name="pruned", direction="maximize", pruner=_PruneAfter(800))
    study.optimize(objective, n_trials=1)
    trial = study.trials[0]
    assert trial.state == optuna.trial.TrialState.PRUNED
    assert sorted(trial.intermediate_values) == [400, 800]
    # The Rust loop stopped there and kept a checkpoint to resume: the run went no further.
    run_dir = os.path.join(str(tmp_path), "pruned", f"trial-{trial.number}")
    evaluations = open(os.path.join(run_dir, "evaluations.csv")).read().split()
    assert int(evaluations[-1].split(",")[0]) == 800
    assert os.path.exists(os.path.join(run_dir, "checkpoint.bin"))


def test_two_processes_share_a_study_through_journal_storage(tmp_path):
    journal = tmp_path / "journal.log"
    worker = textwrap.dedent(f"""
        import optuna, regulus.optuna
        from optuna.storages import JournalStorage
        from optuna.storages.journal import JournalFileBackend
        storage = JournalStorage(JournalFileBackend({str(journal)!r}))
        study = optuna.create_study(study_name="shared", storage=storage, load_if_exists=True,
                                    direction="maximize", pruner=optuna.pruners.MedianPruner(n_startup_trials=2))
        space = lambda t: {{"td3.learning_rate": t.suggest_float("lr", 1e-5, 3e-3, log=True)}}
        objective = regulus.optuna.objective("Pendulum-v1", "td3", {str(tmp_path)!r}, space=space,
                                             steps=1200, set={SETTINGS!r})
        study.optimize(objective, n_trials=2)
    """)
    processes = [subprocess.Popen([sys.executable, "-c", worker], stderr=subprocess.PIPE, text=True)
                 for _ in range(2)]
    for p in processes:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    study = optuna.load_study(study_name="shared",
                              storage=optuna.storages.JournalStorage(
                                  optuna.storages.journal.JournalFileBackend(str(journal))))
    finished = [t for t in study.trials if t.state in (optuna.trial.TrialState.COMPLETE,
                                                       optuna.trial.TrialState.PRUNED)]
    assert len(finished) == 4
    # Every trial trained into a directory of its own.
    assert len({t.number for t in finished}) == 4
    assert len(os.listdir(tmp_path / "shared")) == 4
