#!/usr/bin/env python3
"""Train Stable-Baselines3's A2C on CartPole-v1 for 500,000 steps and time it, or record its
learning curve.

    python tools/bench_a2c_sb3.py [--seed 0] [--steps 500000] [--episodes 10]
                                  [--curve [--curve-every 10000] [--curve-episodes 10]]

The counterpart of ``regulus train --env CartPole-v1 --agent a2c`` with its preset
``configs/CartPole-v1.a2c.toml`` (rl-baselines3-zoo's hyperparameters for CartPole-v1, which
are SB3's A2C defaults plus n_envs 8 and ent_coef 0.0): ``A2C("MlpPolicy",
make_vec_env("CartPole-v1", n_envs=8, seed=SEED))`` with n_steps 5, gamma 0.99, gae_lambda
1.0, ent_coef 0.0, vf_coef 0.5, max_grad_norm 0.5, learning_rate 7e-4 (constant), RMSprop
(alpha 0.99, eps 1e-5), normalize_advantage False, separate actor and critic of [64, 64] tanh
with orthogonal init. All of them are written out below, although each is SB3's default
(ent_coef included); only n_envs differs from SB3's default. 500,000 steps are 12,500 rollouts
of 8 x 5 steps, each followed by one gradient step. The model runs on the CPU on one thread
(``torch.set_num_threads(1)``), like regulus.

Two modes:

* default (timed): ``model.learn(steps)`` alone, with no callback, in wall-clock seconds
  (``time.perf_counter``) and CPU seconds, user + system (``time.process_time``); building the
  model and the final evaluation are not in it, and the regulus side is run with
  ``--set loop.eval_every=0``. SB3's own per-iteration ``dump_logs`` (verbose 0, nothing
  printed) is left as SB3 runs it.
* ``--curve`` (not a timing): ``model.learn(steps)`` with a callback that evaluates
  ``--curve-episodes`` deterministic episodes on a separate ``CartPole-v1`` (in a ``Monitor``,
  its first reset seeded ``1_000_000 + step`` as regulus seeds its evaluations) every
  ``--curve-every`` env steps (``num_timesteps``, counted over the 8 envs). It evaluates at
  the start of the first rollout after each multiple and once more at the end of training, so
  that, like regulus's ``loop.eval_every``, it sees the policy *after* the gradient step of the
  rollout that reached the multiple (SB3's ``EvalCallback`` evaluates in ``_on_step``, before
  that step). 10,000 is a multiple of the 40-step rollout, so the steps are exactly 10,000,
  20,000, ..., 500,000. The evaluation draws no torch random numbers (greedy actions) and uses
  its own env, so the training run is the same as in the timed mode. The ``seconds`` printed
  in this mode include the evaluations (``curve_eval_seconds`` of them) and are not the
  benchmark's.

Either way, after training ``evaluate_policy`` runs ``--episodes`` deterministic episodes on a
fresh ``CartPole-v1`` (in a ``Monitor``, seeded with 0): the final return.

Prints one JSON line: seed, steps, n_envs, seconds, cpu_seconds, build_seconds, mean_return,
std_return, returns, threads, the versions of Python, torch, stable-baselines3, gymnasium and
numpy, and with ``--curve`` also ``curve`` ([[step, mean return, std return], ...]),
``curve_episodes`` and ``curve_eval_seconds``.

Environment: ``OPENBLAS_CORETYPE``/``OPENBLAS_L2_SIZE`` are dropped and BLAS/OpenMP thread
counts default to 1 (tools/sb3_timing.py, which also does the thread setting, the timing, the
final evaluation and the JSON line).
"""

import argparse
import functools
import sys
import time

import sb3_timing  # first: it sets the thread environment before numpy loads
import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from stable_baselines3 import A2C  # noqa: E402
from stable_baselines3.common.callbacks import BaseCallback  # noqa: E402
from stable_baselines3.common.env_util import make_vec_env  # noqa: E402
from stable_baselines3.common.evaluation import evaluate_policy  # noqa: E402
from stable_baselines3.common.monitor import Monitor  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv  # noqa: E402

ENV_ID = "CartPole-v1"
N_ENVS = 8


class LearningCurve(BaseCallback):
    """Deterministic evaluations every ``every`` env steps, after the gradient step of the
    rollout that reached each multiple (see the module docs). Writes them into ``record``
    (``curve``, ``curve_episodes``, ``curve_eval_seconds``), which sb3_timing prints after
    training."""

    def __init__(self, every, episodes, record):
        super().__init__()
        self.every, self.episodes, self.record = every, episodes, record
        self.next_due = every
        record.update(curve=[], curve_episodes=episodes, curve_eval_seconds=0.0)
        self.eval_env = DummyVecEnv([lambda: Monitor(gym.make(ENV_ID))])

    def _evaluate_if_due(self):
        if self.num_timesteps < self.next_due:
            return
        start = time.perf_counter()
        self.eval_env.seed(1_000_000 + self.num_timesteps)
        returns, _lengths = evaluate_policy(
            self.model, self.eval_env, n_eval_episodes=self.episodes, deterministic=True,
            return_episode_rewards=True,
        )
        self.record["curve"].append([self.num_timesteps, float(np.mean(returns)), float(np.std(returns))])
        self.record["curve_eval_seconds"] += time.perf_counter() - start
        while self.next_due <= self.num_timesteps:
            self.next_due += self.every

    def _on_rollout_start(self):
        self._evaluate_if_due()

    def _on_step(self):
        return True

    def _on_training_end(self):
        self._evaluate_if_due()


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps", type=int, default=500_000)
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--curve", action="store_true", help="record a learning curve (not timed)")
    parser.add_argument("--curve-every", type=int, default=10_000)
    parser.add_argument("--curve-episodes", type=int, default=10)
    args = parser.parse_args(argv)

    record = {"seed": args.seed, "steps": args.steps, "n_envs": N_ENVS}
    curve = LearningCurve(args.curve_every, args.curve_episodes, record) if args.curve else None

    def build_model():
        model = A2C(
            "MlpPolicy",
            make_vec_env(ENV_ID, n_envs=N_ENVS, seed=args.seed),
            learning_rate=7e-4,
            n_steps=5,
            gamma=0.99,
            gae_lambda=1.0,
            ent_coef=0.0,
            vf_coef=0.5,
            max_grad_norm=0.5,
            rms_prop_eps=1e-5,  # with use_rms_prop: RMSprop(alpha=0.99, eps=1e-5)
            use_rms_prop=True,
            normalize_advantage=False,
            policy_kwargs=dict(
                net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=torch.nn.Tanh, ortho_init=True
            ),
            seed=args.seed,
            device="cpu",
            verbose=0,
        )
        if curve is not None:
            # sb3_timing calls model.learn(total_timesteps=steps); this instance attribute
            # hands it the callback too.
            model.learn = functools.partial(model.learn, callback=curve)
        return model

    sb3_timing.time_and_evaluate(ENV_ID, build_model, args.steps, args.episodes, record)
    return 0


if __name__ == "__main__":
    sys.exit(main())
