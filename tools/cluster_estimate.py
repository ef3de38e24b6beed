#!/usr/bin/env python3
"""The training wall clock of a reproduction on N nodes x C cores, on paper: the per-job CPU
estimates of `regulus reproduce --plan` (its table on stdin or in a file), scheduled longest
first onto single-core slots, as Ray schedules the tasks of `python -m regulus.reproduce`.

    regulus reproduce --plan --full > plan.txt && python3 tools/cluster_estimate.py plan.txt
"""
import heapq
import sys


def jobs(lines):
    """(name, est. CPU s) of each row of the plan's table: job, steps, steps/s, est. CPU s."""
    rows = []
    for line in lines:
        cells = line.split()
        if len(cells) == 4 and cells[1].isdigit():
            rows.append((cells[0], float(cells[3])))
    return rows


def makespan(seconds, slots):
    """List scheduling: each job, in order, goes to the slot that frees first."""
    free = [0.0] * slots
    for s in seconds:
        heapq.heappush(free, heapq.heappop(free) + s)
    return max(free)


def main():
    rows = jobs(open(sys.argv[1]) if len(sys.argv) > 1 else sys.stdin)
    if not rows:
        sys.exit("no job rows found: give the table that `regulus reproduce --plan` prints")
    seconds = sorted((s for _, s in rows), reverse=True)
    total, longest = sum(seconds), seconds[0]
    name = max(rows, key=lambda r: r[1])[0]
    print(f"{len(rows)} jobs, {total:.0f} CPU s ({total / 3600:.1f} h); the longest, {name}, {longest:.0f} s")
    print("| nodes x cores | slots | training wall clock | bound max(longest, total / slots) |")
    print("|---|---|---|---|")
    for nodes, cores in [(1, 2), (1, 16), (4, 16), (8, 16), (16, 16), (64, 16)]:
        slots = nodes * cores
        print(f"| {nodes} x {cores} | {slots} | {makespan(seconds, slots) / 60:.1f} min | "
              f"{max(longest, total / slots) / 60:.1f} min |")


if __name__ == "__main__":
    main()
