#!/usr/bin/env python3
"""Time python-control's dlqe on the problems crates/regulus/benches/kalman.rs times (from
tests/fixtures/kalman/kalman.json): the cart-pole measured at x and theta (n = 4) and a random
system with three outputs (n = 8).

    python tools/bench_kalman_control.py [--repeat 7] [--json]

timeit with an automatically chosen loop count (>= 0.2 s per repeat), best and median of the
repeats, in microseconds per call, with one BLAS thread. python-control gets G = I and the
symmetrized G Qn G' (its exact symmetry check would refuse rounding), as the fixture script does.
"""

import argparse
import json
import os
import sys
import timeit

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import control
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CASES = {"dlqe_cartpole_n4": "cartpole_balance_discrete", "dlqe_random_n8": "discrete_n8_p3_k2_stable"}


def time_us(fn, repeat):
    timer = timeit.Timer(fn)
    number, _ = timer.autorange()
    runs = timer.repeat(repeat=repeat, number=max(number, 1))
    per_call = sorted(t / max(number, 1) * 1e6 for t in runs)
    return {"best_us": per_call[0], "median_us": per_call[len(per_call) // 2], "loops": number}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    with open(os.path.join(ROOT, "tests", "fixtures", "kalman", "kalman.json")) as f:
        fixture = json.load(f)
    cases = {c["name"]: c for c in fixture["random"] + fixture["plants"]}
    out = {"control": control.__version__, "numpy": np.__version__}
    for bench, name in CASES.items():
        c = cases[name]
        a, g, cm, qn, rn = (np.array(c[k], dtype=float) for k in ("a", "g", "c", "qn", "rn"))
        w = g @ qn @ g.T
        w = (w + w.T) / 2
        eye = np.eye(a.shape[0])
        out[bench] = time_us(lambda: control.dlqe(a, eye, cm, w, rn), args.repeat)
    if args.json:
        print(json.dumps(out))
    else:
        for bench in CASES:
            t = out[bench]
            print(f"python-control {bench}: best {t['best_us']:.1f} us, median {t['median_us']:.1f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())
