#!/usr/bin/env python3
"""Write the independent reference for regulus' POMDP solvers on the tiger problem
(configs/pomdp/tiger.POMDP), computed without α-vectors.

Run from the repository root with a Python that has numpy:

    python tools/make_pomdp_fixtures.py

The tiger's belief is one number, p = P(tiger-left), so value iteration can run on the belief
itself: V on a grid of 2,000,001 points over [0, 1], the successor beliefs read off the grid by
linear interpolation, iterated from V = 0 until a sweep changes V by less than 1e-11. For each p:

* listen: -1 + 0.95 (P(hear left) V(p_left) + P(hear right) V(p_right)), hearing the tiger's
  side with probability 0.85, p_left = 0.85 p / P(hear left), p_right = 0.15 p / P(hear right);
* open-left: -100 p + 10 (1 - p) + 0.95 V(0.5), and open-right the mirror image (opening
  places the tiger at random again, and what is heard then says nothing).

It writes tests/fixtures/pomdp/tiger.json: V at p = 0.5 (the start), V at a few other beliefs,
and the interval of beliefs where listening is optimal (outside it, open the far door).
"""

import numpy as np

from fixture_files import dump

GAMMA, ACCURACY = 0.95, 0.85
POINTS = 2_000_001


def main():
    p = np.linspace(0.0, 1.0, POINTS)
    hear_left = ACCURACY * p + (1 - ACCURACY) * (1 - p)
    hear_right = 1 - hear_left
    p_left = ACCURACY * p / hear_left
    p_right = (1 - ACCURACY) * p / hear_right
    v = np.zeros_like(p)
    for sweep in range(100_000):
        at = lambda q: np.interp(q, p, v)  # noqa: E731
        listen = -1 + GAMMA * (hear_left * at(p_left) + hear_right * at(p_right))
        reset = GAMMA * at(0.5)
        open_left = -100 * p + 10 * (1 - p) + reset
        open_right = 10 * p - 100 * (1 - p) + reset
        new = np.maximum(listen, np.maximum(open_left, open_right))
        change = np.abs(new - v).max()
        v = new
        if change < 1e-11:
            break
    best = np.argmax(np.stack([listen, open_left, open_right]), axis=0)
    listening = p[best == 0]
    dump("pomdp", "tiger.json", {
        "source": "tools/make_pomdp_fixtures.py: value iteration on the belief p = P(tiger-left), "
                  f"{POINTS} grid points, linear interpolation, {sweep + 1} sweeps to a change below 1e-11",
        "grid_spacing": 1.0 / (POINTS - 1),
        "value_at_start": float(np.interp(0.5, p, v)),
        "values": {str(q): float(np.interp(q, p, v)) for q in (0.0, 0.1, 0.25, 0.75, 0.9, 1.0)},
        "listen_from": float(listening.min()),
        "listen_to": float(listening.max()),
        "actions_outside": {"below": "open-left", "above": "open-right"},
    })


if __name__ == "__main__":
    main()
