"""What tools/bench_dqn_sb3.py and tools/bench_td3_sb3.py share: one thread everywhere, the
timing of ``model.learn``, the deterministic evaluation and the JSON line they print.

Import it before numpy: on this machine ``OPENBLAS_CORETYPE`` and ``OPENBLAS_L2_SIZE``, when
set, make numpy markedly slower, so they are removed from this process's environment, and
the OpenMP/BLAS thread counts default to 1 — both only take effect before numpy is imported.
"""

import json
import os
import platform
import time

for _var in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE"):
    if _var in os.environ:
        del os.environ[_var]
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import stable_baselines3  # noqa: E402
import torch  # noqa: E402
from stable_baselines3.common.evaluation import evaluate_policy  # noqa: E402
from stable_baselines3.common.monitor import Monitor  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv  # noqa: E402


def time_and_evaluate(env_id, build_model, steps, episodes, record, threads=1):
    """Builds the model on ``threads`` torch threads (intra-op; inter-op 1), times ``model.learn(steps)`` (wall-clock and CPU
    seconds), evaluates ``episodes`` deterministic episodes on a fresh ``env_id`` in a
    ``Monitor`` seeded with 0, and prints ``record`` with the timings, the returns, the thread
    count and the versions as one JSON line."""
    torch.set_num_threads(threads)
    try:
        torch.set_num_interop_threads(1)
    except RuntimeError:  # already set (only possible before any parallel work)
        pass

    start = time.perf_counter()
    model = build_model()
    build_seconds = time.perf_counter() - start

    start, cpu_start = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=steps)
    seconds = time.perf_counter() - start
    cpu_seconds = time.process_time() - cpu_start

    eval_env = DummyVecEnv([lambda: Monitor(gym.make(env_id))])
    eval_env.seed(0)
    returns, _lengths = evaluate_policy(
        model, eval_env, n_eval_episodes=episodes, deterministic=True, return_episode_rewards=True
    )
    returns = [float(r) for r in returns]
    print(
        json.dumps(
            {
                **record,
                "seconds": seconds,
                "cpu_seconds": cpu_seconds,
                "build_seconds": build_seconds,
                "mean_return": float(np.mean(returns)),
                "std_return": float(np.std(returns)),
                "returns": returns,
                "threads": torch.get_num_threads(),
                "python": platform.python_version(),
                "torch": torch.__version__,
                "stable_baselines3": stable_baselines3.__version__,
                "gymnasium": gym.__version__,
                "numpy": np.__version__,
            }
        )
    )
