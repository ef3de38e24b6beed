#!/usr/bin/env python3
"""Write the python-control reference fixtures for regulus' Kalman gains (control/kalman.rs).

Run from the repository root with a Python that has numpy, scipy and python-control:

    python tools/make_kalman_fixtures.py

It writes tests/fixtures/kalman/kalman.json with

* random systems, n = 1..8 states, p = 1..3 measured outputs (p <= n), process noise through a
  random G (n x k, k = 1..n) with a random positive semidefinite Qn and a random positive
  definite Rn, continuous (control.lqe) and discrete (control.dlqe), stable and unstable A;
* the three balance plants of tests/fixtures/riccati/balance.json (continuous, and zero-order
  hold at dt = 0.025 s), measuring the positions only (pendulum: theta; cart-pole: x, theta;
  Furuta: phi, theta), with G = I, Qn = 1e-4 I and Rn = sigma^2 I, sigma = 0.01.

For each: python-control's L, P and poles, and (discrete) M = P C' (C P C' + Rn)^-1 and
Z = P - M C P, MATLAB's filter gain and a-posteriori covariance. Each P is also checked against
SciPy's Riccati solver on the dual pair (A', C') before it is written.
"""

import json
import os

import control
import numpy as np
import scipy
import scipy.linalg as sla

from fixture_files import ROOT, dump

SEED = 20261218


def rows(m):
    return np.atleast_2d(np.asarray(m, dtype=float)).tolist()


def pairs(values):
    return [[float(np.real(v)), float(np.imag(v))] for v in sorted(values, key=lambda z: (z.real, z.imag))]


def case(name, kind, a, g, c, qn, rn):
    # python-control checks G Qn G' for exact symmetry, which rounding can break: it gets
    # G = I and the symmetrized G Qn G' (the same filter); the fixture keeps G and Qn.
    w = g @ qn @ g.T
    w = (w + w.T) / 2
    eye = np.eye(a.shape[0])
    if kind == "continuous":
        l, p, e = control.lqe(a, eye, c, w, rn)
        p_scipy = sla.solve_continuous_are(a.T, c.T, w, rn)
        extra = {}
    else:
        l, p, e = control.dlqe(a, eye, c, w, rn)
        p_scipy = sla.solve_discrete_are(a.T, c.T, w, rn)
        m = p @ c.T @ np.linalg.inv(c @ p @ c.T + rn)
        z = p - m @ c @ p
        assert np.allclose(l, a @ m, rtol=1e-9, atol=1e-12), name
        extra = {"m": rows(m), "z": rows((z + z.T) / 2)}
    l, p = np.asarray(l), np.asarray(p)
    assert np.allclose(p, p_scipy, rtol=1e-8, atol=1e-12 * max(1.0, np.abs(p).max())), name
    poles = np.linalg.eigvals(a - l @ c)
    assert (poles.real < 0).all() if kind == "continuous" else (np.abs(poles) < 1).all(), name
    return {
        "name": name,
        "kind": kind,
        "a": rows(a),
        "g": rows(g),
        "c": rows(c),
        "qn": rows(qn),
        "rn": rows(rn),
        "l": rows(l),
        "p": rows(p),
        "poles": pairs(e),
        **extra,
    }


def random_cases(rng):
    cases = []
    for n in range(1, 9):
        for p in range(1, min(n, 3) + 1):
            k = int(rng.integers(1, n + 1))
            for variant in ("stable", "unstable"):
                a = rng.standard_normal((n, n))
                shift = (-0.5 if variant == "stable" else 0.7) - np.max(np.linalg.eigvals(a).real)
                radius = np.max(np.abs(np.linalg.eigvals(a)))
                g = rng.standard_normal((n, k))
                x = rng.standard_normal((k, k))
                qn = x @ x.T + 0.05 * np.eye(k)
                qn = (qn + qn.T) / 2
                y = rng.standard_normal((p, p))
                rn = y @ y.T + 0.1 * np.eye(p)
                rn = (rn + rn.T) / 2
                c = rng.standard_normal((p, n))
                for kind, aa in (
                    ("continuous", a + shift * np.eye(n)),
                    ("discrete", a * ((0.8 if variant == "stable" else 1.3) / radius)),
                ):
                    obsv = np.vstack([c @ np.linalg.matrix_power(aa, i) for i in range(n)])
                    assert np.linalg.matrix_rank(obsv) == n
                    cases.append(case(f"{kind}_n{n}_p{p}_k{k}_{variant}", kind, aa, g, c, qn, rn))
    return cases


def plant_cases():
    with open(os.path.join(ROOT, "tests", "fixtures", "riccati", "balance.json")) as f:
        balance = json.load(f)
    measured = {
        "pendulum_balance": ["theta"],
        "cartpole_balance": ["x", "theta"],
        "furuta_balance": ["phi", "theta"],
    }
    cases = []
    for plant, outputs in measured.items():
        states = balance[plant]["states"]
        n = len(states)
        c = np.zeros((len(outputs), n))
        for i, s in enumerate(outputs):
            c[i, states.index(s)] = 1.0
        for kind in ("continuous", "discrete"):
            a = np.array(balance[plant][kind]["a"])
            cases.append(
                case(f"{plant}_{kind}", kind, a, np.eye(n), c, 1e-4 * np.eye(n), 1e-4 * np.eye(len(outputs)))
            )
            cases[-1]["states"] = states
            cases[-1]["measured"] = outputs
    return cases


def main():
    rng = np.random.default_rng(SEED)
    meta = {
        "generator": "tools/make_kalman_fixtures.py",
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "control": control.__version__,
        "seed": SEED,
    }
    dump("kalman", "kalman.json", {"meta": meta, "random": random_cases(rng), "plants": plant_cases()})


if __name__ == "__main__":
    main()
