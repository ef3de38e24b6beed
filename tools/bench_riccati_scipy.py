#!/usr/bin/env python3
"""Time SciPy's Riccati solvers on the cart-pole balance problem (n = 4, m = 1), the matrices
of tests/fixtures/riccati/balance.json that crates/regulus/benches/riccati.rs also times.

    python tools/bench_riccati_scipy.py [--repeat 7] [--json]

For each solver: timeit with an automatically chosen loop count (>= 0.2 s per repeat), best
and median of the repeats, in microseconds per call, with one BLAS thread. --json prints one JSON
object instead.
"""

import argparse
import json
import os
import sys
import timeit

# One BLAS thread, like the Rust side: on a small machine a multi-threaded BLAS spends more
# time waking threads than computing 8x8 problems (measured here: ~3x slower, far noisier).
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np
import scipy
import scipy.linalg as sla

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def problem(kind):
    with open(os.path.join(ROOT, "tests", "fixtures", "riccati", "balance.json")) as f:
        c = json.load(f)["cartpole_balance"][kind]
    return [np.array(c[k], dtype=float) for k in ("a", "b", "q", "r")]


def time_us(fn, repeat):
    timer = timeit.Timer(fn)
    number, _ = timer.autorange()
    number = max(number, 1)
    # autorange stops at >= 0.2 s; runs = that many calls per repeat.
    runs = timer.repeat(repeat=repeat, number=number)
    per_call = sorted(t / number * 1e6 for t in runs)
    return {"best_us": per_call[0], "median_us": per_call[len(per_call) // 2], "loops": number}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    a, b, q, r = problem("continuous")
    ad, bd, qd, rd = problem("discrete")
    out = {
        "scipy": scipy.__version__,
        "numpy": np.__version__,
        "care_cartpole_n4": time_us(lambda: sla.solve_continuous_are(a, b, q, r), args.repeat),
        "dare_cartpole_n4": time_us(lambda: sla.solve_discrete_are(ad, bd, qd, rd), args.repeat),
    }
    if args.json:
        print(json.dumps(out))
    else:
        for name in ("care_cartpole_n4", "dare_cartpole_n4"):
            t = out[name]
            print(f"scipy {name}: best {t['best_us']:.1f} us, median {t['median_us']:.1f} us "
                  f"({t['loops']} loops x {args.repeat})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
