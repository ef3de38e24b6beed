#!/usr/bin/env python3
"""Writes tests/fixtures/gym/*.json: Gymnasium's Pendulum-v1 and CartPole-v1 trajectories from
fixed initial states under fixed action sequences, for the exact-port test in
crates/regulus/tests/gym_ports.rs.

Usage: python tools/make_gym_fixtures.py   (needs `pip install gymnasium numpy`)
"""
import json
import pathlib

import gymnasium as gym
import numpy as np

OUT = pathlib.Path(__file__).resolve().parent.parent / "tests" / "fixtures" / "gym"


def record(env_id, initial_state, actions):
    env = gym.make(env_id)
    env.reset(seed=0)
    env.unwrapped.state = np.array(initial_state, dtype=np.float64)
    rows = []
    for a in actions:
        act = np.array([a], dtype=np.float32) if env_id == "Pendulum-v1" else int(a)
        obs, reward, terminated, truncated, _ = env.step(act)
        rows.append(
            {
                "action": a,
                "state": [float(v) for v in env.unwrapped.state],
                "obs": [float(v) for v in obs],
                "reward": float(reward),
                "terminated": bool(terminated),
                "truncated": bool(truncated),
            }
        )
        if terminated or truncated:
            break
    return {"env": env_id, "gymnasium": gym.__version__, "initial_state": initial_state, "steps": rows}


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(2024)
    cases = []
    # Pendulum-v1: torques that are exact in float32 (multiples of 1/16), some beyond the
    # ±2 limit to exercise the clip; run past 200 steps to see the time limit truncate.
    for init in ([3.0, 0.0], [-0.5, 1.5], [0.1, -7.9], [2.9, 7.5]):
        actions = [float(np.round(rng.uniform(-3, 3) * 16) / 16) for _ in range(210)]
        cases.append(record("Pendulum-v1", init, actions))
    # CartPole-v1: random pushes until it terminates; one balanced sequence to the limit.
    for init in ([0.0, 0.0, 0.02, 0.0], [0.03, -0.02, -0.04, 0.03], [1.0, 0.5, 0.1, -0.2]):
        actions = [int(rng.integers(0, 2)) for _ in range(600)]
        cases.append(record("CartPole-v1", init, actions))
    # A bang-bang controller that keeps the pole up reaches the 500-step limit.
    env = gym.make("CartPole-v1")
    env.reset(seed=0)
    env.unwrapped.state = np.array([0.0, 0.0, 0.01, 0.0])
    actions, state = [], env.unwrapped.state.copy()
    for _ in range(520):
        a = int(state[2] + 0.3 * state[3] + 0.01 * state[0] + 0.05 * state[1] > 0)
        actions.append(a)
        state, _, term, trunc, _ = env.step(a)
        if term or trunc:
            break
    cases.append(record("CartPole-v1", [0.0, 0.0, 0.01, 0.0], actions))
    for i, case in enumerate(cases):
        (OUT / f"{case['env']}_{i}.json").write_text(json.dumps(case, indent=1))
    print(f"wrote {len(cases)} fixtures to {OUT}")


if __name__ == "__main__":
    main()
