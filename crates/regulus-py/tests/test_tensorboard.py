"""The TensorBoard events of a run, read by TensorBoard's own ``EventAccumulator``: Stable-
Baselines3's tags, with the steps and values of the CSV logs, and no step twice after a resume.

Skipped when TensorBoard is not installed, except where REGULUS_REQUIRE_SB3=1 (as ``.ci/run``
sets, with TensorBoard in its venv).
"""
import csv
import os

import numpy as np
import pytest

if os.environ.get("REGULUS_REQUIRE_SB3") == "1":
    import tensorboard  # noqa: F401  (CI: a missing TensorBoard is an error, not a skip)
else:
    pytest.importorskip("tensorboard")

from tensorboard.backend.event_processing.event_accumulator import EventAccumulator  # noqa: E402

import regulus  # noqa: E402

LOOP = "[loop]\ntotal_steps = 1500\nlearning_starts = 200\neval_every = 500\neval_episodes = 1\n" \
       "log_updates_every = 50\ncheckpoint_every = 400\n"


def _events(path):
    acc = EventAccumulator(str(path), size_guidance={"scalars": 0})
    acc.Reload()
    return acc


def _rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def _series(acc, tag):
    events = acc.Scalars(tag)
    return [e.step for e in events], np.array([e.value for e in events])


def _train(tmp_path, name, agent, env, section, **kw):
    out = tmp_path / name
    regulus.train(env, agent, str(out), config=f"{LOOP}[{agent}]\nhidden = [16, 16]\n{section}", **kw)
    return out


def test_a_td3_run_logs_sb3s_tags_with_the_csvs_values(tmp_path):
    run = _train(tmp_path, "td3", "td3", "Pendulum-v1", "")
    acc = _events(run / "tb")
    tags = set(acc.Tags()["scalars"])
    for tag in ("rollout/ep_rew_mean", "rollout/ep_len_mean", "eval/mean_reward", "eval/mean_ep_length",
                "train/critic_loss", "train/actor_loss", "train/mean_q", "train/learning_rate", "time/fps"):
        assert tag in tags, f"{tag} missing from {sorted(tags)}"
    evaluations = _rows(run / "evaluations.csv")
    steps, values = _series(acc, "eval/mean_reward")
    assert steps == [int(r["step"]) for r in evaluations]
    np.testing.assert_allclose(values, [float(r["mean_return"]) for r in evaluations], rtol=1e-6)
    assert all(v == 200 for v in _series(acc, "eval/mean_ep_length")[1])
    # The complete windows of updates.csv (the last row, a partial window, is not an event).
    updates = _rows(run / "updates.csv")
    steps, values = _series(acc, "train/mean_q")
    assert steps == [int(r["step"]) for r in updates][: len(steps)] and len(steps) >= len(updates) - 1
    np.testing.assert_allclose(values, [float(r["mean_q"]) for r in updates][: len(steps)], rtol=1e-6)
    steps, values = _series(acc, "train/critic_loss")
    np.testing.assert_allclose(values, [float(r["loss"]) for r in updates][: len(steps)], rtol=1e-6)
    # SB3's ep_rew_mean: the mean over the last 100 episodes.
    episodes = _rows(run / "episodes.csv")
    returns = [float(r["return"]) for r in episodes]
    steps, values = _series(acc, "rollout/ep_rew_mean")
    assert steps == [int(r["step"]) for r in episodes]
    np.testing.assert_allclose(values, [np.mean(returns[max(0, i - 99): i + 1]) for i in range(len(returns))],
                               rtol=1e-6)
    assert all(v > 0 for v in _series(acc, "time/fps")[1])
    # The over-estimation bound, a second line on the train/mean_q chart.
    bound = _events(run / "tb" / "q_bound")
    assert "train/mean_q" in bound.Tags()["scalars"]
    assert np.all(np.isfinite(_series(bound, "train/mean_q")[1]))


def test_sac_and_dqn_log_their_own_scalars(tmp_path):
    sac = _events(_train(tmp_path, "sac", "sac", "Pendulum-v1", "") / "tb")
    steps, alpha = _series(sac, "train/entropy_coef")
    assert len(steps) > 3 and np.all(alpha > 0) and alpha[0] != alpha[-1]
    dqn = _events(_train(tmp_path, "dqn", "dqn", "CartPole-v1", "exploration_fraction = 0.9\n") / "tb")
    tags = set(dqn.Tags()["scalars"])
    assert {"train/loss", "rollout/exploration_rate", "train/mean_q"} <= tags
    assert "train/critic_loss" not in tags
    # ε decays linearly from 1 to 0.05 over 90 % of the 1500 steps.
    steps, eps = _series(dqn, "rollout/exploration_rate")
    expected = [max(0.05, 1 - 0.95 * s / 1350) for s in steps]
    np.testing.assert_allclose(eps, expected, rtol=1e-6)
    assert eps[0] > eps[-1]


def test_a_resumed_run_shows_every_step_once_with_the_straight_runs_values(tmp_path):
    straight = _train(tmp_path, "straight", "td3", "Pendulum-v1", "")
    split = _train(tmp_path, "split", "td3", "Pendulum-v1", "", callback=lambda p: p["step"] < 900)
    regulus.train("", "", str(split), resume=True)
    a, b = _events(straight / "tb"), _events(split / "tb")
    assert set(a.Tags()["scalars"]) == set(b.Tags()["scalars"])
    for tag in a.Tags()["scalars"]:
        sa, va = _series(a, tag)
        sb, vb = _series(b, tag)
        assert sb == sorted(set(sb)), f"{tag}: a step twice or out of order: {sb}"
        if tag != "time/fps":
            assert sa == sb, f"{tag}: {sa} != {sb}"
            np.testing.assert_array_equal(va, vb, err_msg=tag)


def test_tensorboard_false_writes_no_events(tmp_path):
    out = tmp_path / "quiet"
    regulus.train("Pendulum-v1", "td3", str(out), steps=300, set={"loop.tensorboard": False, "loop.eval_every": 0})
    assert not (out / "tb").exists()
