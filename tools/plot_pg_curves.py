#!/usr/bin/env python3
"""Learning curves of tools/acceptance_policy_gradients.sh's CartPole-v1 rows in one figure.

    python tools/plot_pg_curves.py [OUT]     (default OUT: out/acceptance-pg; needs matplotlib)

Reads OUT/<row>-seed<S>/evaluations.csv (step, mean return of 10 deterministic episodes) of
the rows a2c-cartpole, reinforce-value, reinforce-none and qac, and draws per row the mean over
its seeds with a min–max band, into OUT/cartpole_curves.png. Prints per row the spread that
the slides' argument for baselines is about: the mean over evaluation steps of the standard
deviation across seeds, and the mean of the per-evaluation standard deviation across episodes.
"""

import csv
import glob
import os
import statistics
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ROWS = [
    ("a2c-cartpole", "A2C"),
    ("reinforce-value", "REINFORCE, value baseline"),
    ("reinforce-none", "REINFORCE, no baseline"),
    ("qac", "simple actor-critic (qac)"),
]


def read(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return [(int(r["step"]), float(r["mean_return"]), float(r["std_return"])) for r in rows]


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "out/acceptance-pg"
    fig, ax = plt.subplots(figsize=(9, 5))
    for row, label in ROWS:
        runs = [read(p) for p in sorted(glob.glob(os.path.join(out, f"{row}-seed*", "evaluations.csv")))]
        if not runs:
            continue
        n = min(len(r) for r in runs)
        # Steps differ slightly between seeds when a rollout ends past a multiple (REINFORCE):
        # the curves are aligned by evaluation index, at the first seed's steps.
        steps = [runs[0][i][0] for i in range(n)]
        means = [statistics.mean(r[i][1] for r in runs) for i in range(n)]
        lows = [min(r[i][1] for r in runs) for i in range(n)]
        highs = [max(r[i][1] for r in runs) for i in range(n)]
        line = ax.plot(steps, means, label=f"{label}, mean of {len(runs)} seeds")[0]
        ax.fill_between(steps, lows, highs, color=line.get_color(), alpha=0.2)
        across_seeds = statistics.mean(statistics.pstdev(r[i][1] for r in runs) for i in range(n))
        within = statistics.mean(statistics.mean(r[i][2] for r in runs) for i in range(n))
        print(f"{label:32s} std across seeds {across_seeds:7.1f}   std across episodes {within:7.1f}")
    ax.set_xlabel("env steps")
    ax.set_ylabel("mean return, 10 deterministic episodes")
    ax.set_title("CartPole-v1: the policy-gradient family (bands: min–max over seeds)")
    ax.set_ylim(0, 520)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    path = os.path.join(out, "cartpole_curves.png")
    fig.savefig(path, dpi=110, bbox_inches="tight")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
