#!/usr/bin/env python3
"""Draw the A2C-on-CartPole-v1 learning curves of regulus and Stable-Baselines3 side by side
and check, at each evaluation step, whether regulus's mean lies inside SB3's band.

    python tools/plot_a2c_sb3.py [DIR]        (default: out/bench-a2c)

Reads what ``CURVES=1 tools/bench_a2c_sb3.sh`` leaves in DIR/curves/: ``sb3-seedS.json`` (the
JSON line of ``tools/bench_a2c_sb3.py --curve``, its ``curve`` = [[step, mean return, std],
...]) and ``regulus-seedS.csv`` (the run's ``evaluations.csv``: step, mean_return, ...). Each
point is the mean return of 10 deterministic episodes on a separate env, every 10,000 env
steps, after that rollout's gradient step. Only seeds both sides have, and steps every run
has, are used.

Writes DIR/a2c_cartpole_sb3.png: x = env steps, y = mean evaluation return; for each side the
mean over the seeds (line) and the min-max over the seeds (band). Prints, per evaluation
step, SB3's min / mean / max, regulus's min / mean / max and whether regulus's mean lies inside
SB3's min-max band (bounds included), then the fraction of steps where it does; also the
reverse check (SB3's mean inside regulus's band), the number of steps where SB3's band is the
single point 500 (every SB3 seed at CartPole-v1's ceiling, so "inside" means regulus's mean is
500 too, and a late learning phase of all-500 steps inflates the fraction), the fraction over
the other steps alone, and each side's mean over all evaluation steps. The same text goes to
DIR/equivalence.txt.
"""

import csv
import glob
import json
import os
import re
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.ticker  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402

CEILING = 500.0  # CartPole-v1's longest episode


def load(directory):
    sb3, regulus = {}, {}
    for path in glob.glob(os.path.join(directory, "curves", "sb3-seed*.json")):
        seed = int(re.search(r"seed(\d+)\.json$", path).group(1))
        with open(path) as f:
            record = json.loads(f.read())
        sb3[seed] = {int(step): mean for step, mean, *_ in record["curve"]}
    for path in glob.glob(os.path.join(directory, "curves", "regulus-seed*.csv")):
        m = re.search(r"seed(\d+)\.csv$", path)
        if not m:
            continue
        with open(path) as f:
            regulus[int(m.group(1))] = {int(r["step"]): float(r["mean_return"]) for r in csv.DictReader(f)}
    return sb3, regulus


def stats(values):
    return min(values), sum(values) / len(values), max(values)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    directory = argv[0] if argv else "out/bench-a2c"
    sb3, regulus = load(directory)
    seeds = sorted(set(sb3) & set(regulus))
    if not seeds:
        sys.exit(f"no seed with both curves in {directory}/curves")
    steps = sorted(set.intersection(*(set(c) for s in seeds for c in (sb3[s], regulus[s]))))
    if not steps:
        sys.exit("the curves share no evaluation step")

    lines = [
        f"A2C on CartPole-v1, regulus vs stable-baselines3: mean return of 10 deterministic "
        f"evaluation episodes every {steps[1] - steps[0] if len(steps) > 1 else steps[0]:,} env "
        f"steps, seeds {', '.join(map(str, seeds))}; band = min-max over the seeds",
        f"{'step':>7} | {'SB3 min':>7} {'mean':>7} {'max':>7} | {'reg min':>7} {'mean':>7} "
        f"{'max':>7} | regulus mean in SB3 band",
    ]
    rows, inside, inside_rev, at_ceiling, inside_off_ceiling = [], 0, 0, 0, 0
    for step in steps:
        s = stats([sb3[k][step] for k in seeds])
        g = stats([regulus[k][step] for k in seeds])
        ok = s[0] <= g[1] <= s[2]
        inside += ok
        inside_rev += g[0] <= s[1] <= g[2]
        at_ceiling += s[0] == s[2] == CEILING
        inside_off_ceiling += ok and not s[0] == s[2] == CEILING
        rows.append((step, s, g))
        lines.append(
            f"{step:>7} | {s[0]:7.1f} {s[1]:7.1f} {s[2]:7.1f} | {g[0]:7.1f} {g[1]:7.1f} {g[2]:7.1f} "
            f"| {'yes' if ok else 'NO'}"
        )
    n = len(steps)
    sb3_avg = sum(r[1][1] for r in rows) / n
    reg_avg = sum(r[2][1] for r in rows) / n
    lines += [
        f"regulus's mean inside SB3's min-max band at {inside} of {n} evaluation steps "
        f"({inside / n:.0%})",
        f"(reverse: SB3's mean inside regulus's band at {inside_rev} of {n} ({inside_rev / n:.0%}); "
        f"SB3's band is the single point {CEILING:.0f} at {at_ceiling} of {n} steps)",
        f"at the {n - at_ceiling} steps where SB3's band is not that single point, regulus's mean "
        f"is inside it at {inside_off_ceiling}"
        + (f" ({inside_off_ceiling / (n - at_ceiling):.0%})" if n > at_ceiling else ""),
        f"mean over all evaluation steps: SB3 {sb3_avg:.1f}, regulus {reg_avg:.1f}",
    ]
    text = "\n".join(lines) + "\n"
    print(text, end="")
    with open(os.path.join(directory, "equivalence.txt"), "w") as f:
        f.write(text)

    fig, ax = plt.subplots(figsize=(8, 4.8))
    xs = [r[0] for r in rows]
    for name, idx, color in (("Stable-Baselines3", 1, "tab:blue"), ("regulus", 2, "tab:orange")):
        lo = [r[idx][0] for r in rows]
        mean = [r[idx][1] for r in rows]
        hi = [r[idx][2] for r in rows]
        ax.fill_between(xs, lo, hi, color=color, alpha=0.25, linewidth=0,
                        label=f"{name}, min–max over {len(seeds)} seeds")
        ax.plot(xs, mean, color=color, linewidth=1.8, label=f"{name}, mean of {len(seeds)} seeds")
    ax.set_xlabel("env steps")
    ax.set_ylabel("mean return, 10 deterministic episodes")
    ax.set_title("A2C on CartPole-v1 (rl-zoo hyperparameters, 8 envs): regulus vs SB3")
    ax.set_ylim(0, CEILING * 1.05)
    ax.set_xlim(0, xs[-1])
    ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda x, _: f"{x / 1000:.0f}k"))
    ax.grid(alpha=0.3)
    ax.legend(loc="center right", fontsize=9)
    ax.text(0.01, 0.02, f"regulus's mean inside SB3's band at {inside}/{n} evaluation steps",
            transform=ax.transAxes, va="bottom", fontsize=9)
    fig.tight_layout()
    png = os.path.join(directory, "a2c_cartpole_sb3.png")
    fig.savefig(png, dpi=120)
    print(f"figure: {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
