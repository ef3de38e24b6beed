#!/usr/bin/env python3
"""Write the SciPy reference fixtures for regulus' Riccati solvers and matrix exponential.

Run from the repository root with a Python that has numpy and scipy:

    python tools/make_riccati_fixtures.py

It writes, under tests/fixtures/riccati/:

* random.json   -- random stabilizable systems, n = 1..6 states, m = 1..3 inputs (and two larger
                   ones, n = 9 and 15), with
                   SciPy's solve_continuous_are and solve_discrete_are solutions (P) and gains (K).
                   Some A are unstable on purpose (the Riccati solvers must stabilize them).
* balance.json  -- the three balance plants linearized at upright (pendulum_balance,
                   cartpole_balance, furuta_balance), continuous and zero-order-hold discrete
                   (dt = 0.025 s), with P and K for each.
* expm.json     -- matrices and scipy.linalg.expm of each, for the expm test.

Matrices are stored as lists of rows. The generation is deterministic (fixed numpy seed), so
re-running it reproduces the files up to the last bit of the SciPy/LAPACK build in use.

Angle convention (crates/regulus/src/lib.rs): theta = 0 is upright.
"""

import decimal
import math
import sys

import numpy as np
import scipy
import scipy.linalg as sla
import scipy.signal

from fixture_files import dump

DT = 0.025
SEED = 20250611


def rows(m):
    return np.asarray(m, dtype=float).tolist()


def problem(a, b, q, r, p, k, rel):
    """The fields of one fixture: the data, SciPy's solution and its relative residual."""
    return {
        "a": rows(a),
        "b": rows(b),
        "q": rows(q),
        "r": rows(r),
        "p": rows(p),
        "k": rows(k),
        "scipy_relative_residual": rel,
    }


def care_gain(b, r, p):
    return np.linalg.solve(r, b.T @ p)


def dare_gain(a, b, r, p):
    return np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)


def care_residual(a, b, q, r, p):
    return a.T @ p + p @ a - p @ b @ np.linalg.solve(r, b.T @ p) + q


def dare_residual(a, b, q, r, p):
    return (
        a.T @ p @ a
        - p
        - a.T @ p @ b @ np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)
        + q
    )


def zoh(a, b, dt):
    # Van Loan's augmented matrix: expm([[A, B], [0, 0]] dt) = [[Ad, Bd], [0, I]].
    ad, bd, _, _, _ = scipy.signal.cont2discrete((a, b, np.eye(a.shape[0]), 0), dt, "zoh")
    return ad, bd


def solved(kind, a, b, q, r):
    """P and K from SciPy, with the residual and closed-loop spectral abscissa/radius checked."""
    if kind == "continuous":
        p = sla.solve_continuous_are(a, b, q, r)
        k = care_gain(b, r, p)
        res = care_residual(a, b, q, r, p)
        eig = np.linalg.eigvals(a - b @ k)
        stable = np.max(eig.real) < 0
    else:
        p = sla.solve_discrete_are(a, b, q, r)
        k = dare_gain(a, b, r, p)
        res = dare_residual(a, b, q, r, p)
        eig = np.linalg.eigvals(a - b @ k)
        stable = np.max(np.abs(eig)) < 1
    assert stable, (kind, eig)
    rel = np.linalg.norm(res) / max(np.linalg.norm(p), 1e-300)
    return p, k, rel


def random_spd(rng, m, cond_floor=0.1):
    x = rng.standard_normal((m, m))
    return x @ x.T + cond_floor * np.eye(m)


def random_cases(rng):
    cases = []
    # n = 1..6 with every m, plus two larger sizes: regulus switches its Lyapunov/Stein solver
    # (used in the Newton refinement) from the Kronecker system to an iteration above n = 12.
    sizes = [(n, m) for n in range(1, 7) for m in range(1, 4)] + [(9, 2), (15, 3)]
    for n, m in sizes:
        for variant in ("stable", "unstable"):
            a = rng.standard_normal((n, n))
            # Continuous: shift the spectrum so the abscissa is -0.5 (stable) or +0.7.
            abscissa = np.max(np.linalg.eigvals(a).real)
            shift = (-0.5 if variant == "stable" else 0.7) - abscissa
            a_c = a + shift * np.eye(n)
            # Discrete: scale the spectrum to radius 0.8 (stable) or 1.3 (unstable).
            radius = np.max(np.abs(np.linalg.eigvals(a)))
            a_d = a * ((0.8 if variant == "stable" else 1.3) / radius)
            b = rng.standard_normal((n, m))
            # Q = C'C with C of rank max(1, n - 1): positive semidefinite, usually singular.
            c = rng.standard_normal((max(1, n - 1), n))
            q = c.T @ c
            r = random_spd(rng, m)
            for kind, aa in (("continuous", a_c), ("discrete", a_d)):
                # Generic random (A, B) are controllable; check it so no fixture is degenerate.
                ctrb = np.hstack([np.linalg.matrix_power(aa, i) @ b for i in range(n)])
                assert np.linalg.matrix_rank(ctrb) == n
                p, k, rel = solved(kind, aa, b, q, r)
                cases.append(
                    {
                        "name": f"{kind}_n{n}_m{m}_{variant}",
                        "kind": kind,
                        **problem(aa, b, q, r, p, k, rel),
                    }
                )
    return cases


def pendulum():
    m, l, b, g = 1.0, 1.0, 0.01, 9.81
    a = np.array([[0.0, 1.0], [g / l, -b / (m * l**2)]])
    bb = np.array([[0.0], [1.0 / (m * l**2)]])
    q = np.diag([1.0, 0.2])
    r = np.array([[0.1]])
    params = {"m": m, "l": l, "b": b, "g": g}
    return a, bb, q, r, params, ["theta", "theta_dot"]


def cartpole():
    m, cart, l, g = 1.0, 2.0, 1.0, 9.81
    mass = np.array([[cart + m, m * l / 2], [m * l / 2, m * l**2 / 3]])
    minv = np.linalg.inv(mass)
    # mass @ (xdd, thdd) = (F, m g (l/2) theta)
    a = np.zeros((4, 4))
    a[0, 1] = 1.0
    a[2, 3] = 1.0
    a[1, 2] = minv[0, 1] * m * g * l / 2
    a[3, 2] = minv[1, 1] * m * g * l / 2
    bb = np.zeros((4, 1))
    bb[1, 0] = minv[0, 0]
    bb[3, 0] = minv[1, 0]
    q = np.diag([3.0, 0.1, 2.0, 0.2])
    r = np.array([[0.01]])
    params = {"m": m, "M": cart, "l": l, "b": 0.0, "beta": 0.0, "g": g}
    return a, bb, q, r, params, ["x", "x_dot", "theta", "theta_dot"]


def furuta():
    m_p, m_a, big_m, l_p, l_a, inertia, g = 0.2, 0.01, 1.0, 1.0, 0.5, 1.21e-3, 9.81
    alpha = inertia + (big_m + m_a / 3 + m_p) * l_a**2
    beta = (big_m + m_p / 3) * l_p**2
    gamma = (big_m + m_p / 2) * l_a * l_p
    delta = (big_m + m_p / 2) * g * l_p
    mass = np.array([[alpha, gamma], [gamma, beta]])
    minv = np.linalg.inv(mass)
    # mass @ (phidd, thdd) = (tau, delta theta)
    a = np.zeros((4, 4))
    a[0, 1] = 1.0
    a[2, 3] = 1.0
    a[1, 2] = minv[0, 1] * delta
    a[3, 2] = minv[1, 1] * delta
    bb = np.zeros((4, 1))
    bb[1, 0] = minv[0, 0]
    bb[3, 0] = minv[1, 0]
    q = np.diag([0.3, 0.03, 3.0, 1.0])
    r = np.array([[0.1]])
    params = {
        "m_p": m_p,
        "m_a": m_a,
        "M": big_m,
        "l_p": l_p,
        "l_a": l_a,
        "I": inertia,
        "g": g,
        "alpha": alpha,
        "beta": beta,
        "gamma": gamma,
        "delta": delta,
    }
    return a, bb, q, r, params, ["phi", "phi_dot", "theta", "theta_dot"]


# The thesis' MATLAB gains (seeds/001, section 3.3), for the printout only: the thesis does not
# say whether they are continuous or discrete, nor its sign convention.
THESIS_GAINS = {
    "pendulum_balance": [-19.3141, 6.2241],
    "cartpole_balance": [-15.1744, -18.2369, -134.4547, -36.9102],
    "furuta_balance": [-1.0739, -1.3304, -18.5823, -4.1347],
}


def balance_cases():
    out = {}
    for name, plant in (
        ("pendulum_balance", pendulum),
        ("cartpole_balance", cartpole),
        ("furuta_balance", furuta),
    ):
        a, b, q, r, params, states = plant()
        entry = {"states": states, "params": params}
        p, k, rel = solved("continuous", a, b, q, r)
        entry["continuous"] = problem(a, b, q, r, p, k, rel)
        ad, bd = zoh(a, b, DT)
        pd, kd, reld = solved("discrete", ad, bd, q, r)
        entry["discrete"] = {"dt": DT, **problem(ad, bd, q, r, pd, kd, reld)}
        out[name] = entry
        print(f"{name}: thesis K = {THESIS_GAINS[name]}")
        print(f"  continuous K = {np.array2string(k[0], precision=4)}")
        print(f"  discrete   K = {np.array2string(kd[0], precision=4)} (zoh, dt = {DT})")
    return out


def expm_decimal(a, digits=60):
    """e^A in 60-digit decimal arithmetic (Taylor series of A/2^s, then s squarings), rounded
    to f64: a reference independent of any f64 algorithm, SciPy's included. The sums run in
    the caller's decimal context, which must have the same precision."""
    ctx = decimal.Context(prec=digits)
    n = a.shape[0]
    norm = max(float(np.sum(np.abs(a), axis=0).max()), 1e-300)
    s = max(0, math.ceil(math.log2(norm))) + 10  # ||A / 2^s||_1 <= 2^-10
    scale = ctx.power(decimal.Decimal(2), -s)
    x = [[ctx.multiply(decimal.Decimal(float(a[i, j])), scale) for j in range(n)] for i in range(n)]

    def mul(p, q):
        return [
            [sum((ctx.multiply(p[i][k], q[k][j]) for k in range(n)), decimal.Decimal(0))
             for j in range(n)]
            for i in range(n)
        ]

    ident = [[decimal.Decimal(int(i == j)) for j in range(n)] for i in range(n)]
    result = [row[:] for row in ident]
    term = [row[:] for row in ident]
    for k in range(1, 40):  # (2^-10)^40 / 40! is far below 10^-60
        term = mul(term, x)
        term = [[ctx.divide(v, k) for v in row] for row in term]
        result = [[ctx.add(result[i][j], term[i][j]) for j in range(n)] for i in range(n)]
    for _ in range(s):
        result = mul(result, result)
    return np.array([[float(v) for v in row] for row in result])


def expm_cases(rng):
    cases = []

    def add(name, a):
        a = np.asarray(a, dtype=float)
        with decimal.localcontext(decimal.Context(prec=60)):
            reference = expm_decimal(a)
        cases.append(
            {
                "name": name,
                "a": rows(a),
                "expm": rows(sla.expm(a)),
                "expm_60_digit": rows(reference),
            }
        )

    add("scalar", [[0.7]])
    add("zero_3x3", np.zeros((3, 3)))
    add("nilpotent_4x4", np.diag([1.0, 2.0, 3.0], 1))
    add("rotation", [[0.0, -2.0], [2.0, 0.0]])
    for n, scale in ((3, 1e-3), (3, 0.3), (4, 1.0), (5, 3.0), (6, 10.0), (4, 40.0)):
        x = rng.standard_normal((n, n))
        add(f"random_{n}x{n}_norm{scale:g}", x * (scale / np.linalg.norm(x, 1)))
    # Stable, stiff-ish: negative definite with spread eigenvalues.
    x = rng.standard_normal((5, 5))
    s = -(x @ x.T) - 0.1 * np.eye(5)
    add("negative_definite_5x5", s)
    # The augmented matrix a zero-order hold exponentiates (cart-pole, dt = 0.025).
    a, b, _, _, _, _ = cartpole()
    aug = np.zeros((5, 5))
    aug[:4, :4] = a
    aug[:4, 4:] = b
    add("cartpole_zoh_augmented", aug * DT)
    return cases


def main():
    rng = np.random.default_rng(SEED)
    meta = {
        "generator": "tools/make_riccati_fixtures.py",
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "seed": SEED,
    }
    dump("riccati", "random.json", {"meta": meta, "cases": random_cases(rng)})
    dump("riccati", "balance.json", {"meta": meta, **balance_cases()})
    dump("riccati", "expm.json", {"meta": meta, "cases": expm_cases(rng)})
    return 0


if __name__ == "__main__":
    sys.exit(main())
