#!/usr/bin/env python3
"""Vectorized NumPy value iteration on the 100x100 gridworld of tests/fixtures/mdp/grid100.txt.

Same MDP as crates/regulus/benches/value_iteration.rs: noise 0.2 (intended move 0.8, each
orthogonal move 0.1), moves into walls/edges stay put, living reward 0, gamma 0.9, an exit
cell's only action "exit" pays +1/-1 into a terminal state. One sweep is
    V'(s) = max_a sum_k P[s,a,k] * (R[s,a] + gamma * V[N[s,a,k]])
on dense (S, 4, 3) arrays (exit cells padded to 4 identical actions), fully vectorized.

Prints `numpy_vi_sweeps_per_s <N> checksum_100 <sum of V after 100 sweeps>`.
Run with the venv's interpreter: /tmp/toolsvenv/bin/python tools/bench_value_iteration_numpy.py
"""
import pathlib
import sys
import time

import numpy as np

NOISE, GAMMA, LIVING = 0.2, 0.9, 0.0
MAP = pathlib.Path(__file__).resolve().parent.parent / "tests/fixtures/mdp/grid100.txt"


def build(path):
    rows = [l.strip() for l in path.read_text().splitlines() if l.strip()]
    R, C = len(rows), len(rows[0])
    state = -np.ones((R, C), dtype=np.int64)
    cells = [(r, c) for r in range(R) for c in range(C) if rows[r][c] != "#"]
    for i, (r, c) in enumerate(cells):
        state[r, c] = i
    done = len(cells)
    S = done + 1
    moves = [(-1, 0), (1, 0), (0, -1), (0, 1)]  # up, down, left, right
    N = np.full((S, 4, 3), done, dtype=np.int64)
    P = np.zeros((S, 4, 3))
    Rw = np.zeros((S, 4))
    P[done, :, 0] = 1.0  # terminal: stays at value 0 (reward 0, next = itself)

    def land(r, c, dr, dc):
        nr, nc = r + dr, c + dc
        if 0 <= nr < R and 0 <= nc < C and rows[nr][nc] != "#":
            return state[nr, nc]
        return state[r, c]

    for i, (r, c) in enumerate(cells):
        ch = rows[r][c]
        if ch in "+-":
            N[i, :, 0] = done
            P[i, :, 0] = 1.0
            Rw[i, :] = 1.0 if ch == "+" else -1.0
            continue
        for a, (dr, dc) in enumerate(moves):
            for k, (ddr, ddc, p) in enumerate(
                [(dr, dc, 1 - NOISE), (dc, dr, NOISE / 2), (-dc, -dr, NOISE / 2)]
            ):
                N[i, a, k] = land(r, c, ddr, ddc)
                P[i, a, k] = p
            Rw[i, a] = LIVING
    return N, P, Rw


def sweep(V, N, P, Rw):
    return (Rw + GAMMA * np.einsum("sak,sak->sa", P, V[N])).max(axis=1)


def main():
    N, P, Rw = build(MAP)
    V = np.zeros(N.shape[0])
    for _ in range(100):
        V = sweep(V, N, P, Rw)
    checksum = V.sum()
    best = 0.0
    for _ in range(5):
        start = time.perf_counter()
        sweeps = 0
        while time.perf_counter() - start < 0.4:
            for _ in range(5):
                sweep(V, N, P, Rw)
            sweeps += 5
        best = max(best, sweeps / (time.perf_counter() - start))
    print(f"numpy_vi_sweeps_per_s {best:.1f} checksum_100 {checksum:.10f} states {N.shape[0]} numpy {np.__version__}")


if __name__ == "__main__":
    sys.exit(main())
