"""How far the ant walks to its goals: training episodes' success by the length of the way from
the episode's start to its behaviour goal, per window of env steps, from an AntMaze-U run's replay.

    python docs/results/antmaze_anchor_schedule/reach.py RUN_DIR [RUN_DIR ...] [--window 100000]

Reads the newest checkpoint's replay (``arrays.npz``) and splits it into episodes as
``moves.py`` does. An episode succeeds when its last achieved goal is within 2.5 of the goal it
was given (the AntMaze success radius; the stored goal is the behaviour goal, before HER's
relabelling). The way is the shortest path round the U's inner wall (``x in [-2, 6]``,
``y in [2, 6]`` in the paper frame, ``gsrl.envs.robotics.ant_maze``): the straight line where it
misses the wall, else the line through the wall's corners ``(6, 2)`` and ``(6, 6)``. Each cell:
the share of successes and, in brackets, the episodes in that window whose way had that length.
The evaluation's far task, ``(0, 0)`` to ``(0, 8)``, is a way of about 17.
"""

from __future__ import annotations

import argparse
import itertools
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from moves import newest_replay, spans

RADIUS = 2.5
BINS = (0.0, 2.5, 5.0, 7.5, 10.0, 15.0, 25.0)
WALL = (-2.0, 2.0, 6.0, 6.0)           # the inner wall (x0, y0, x1, y1)
CORNERS = ((6.0, 2.0), (6.0, 6.0))     # its corners a shortest way bends at


def _crosses_wall(p: np.ndarray, q: np.ndarray) -> bool:
    """Whether the segment p -> q enters the wall's open interior (Liang-Barsky clipping)."""
    t0, t1 = 0.0, 1.0
    d = q - p
    for axis, lo, hi in ((0, WALL[0], WALL[2]), (1, WALL[1], WALL[3])):
        if d[axis] == 0.0:
            if not lo < p[axis] < hi:
                return False
            continue
        a, b = sorted(((lo - p[axis]) / d[axis], (hi - p[axis]) / d[axis]))
        t0, t1 = max(t0, a), min(t1, b)
    return t1 - t0 > 1e-9


def way(p: np.ndarray, q: np.ndarray) -> float:
    """Shortest path length from p to q that does not enter the inner wall: straight, else
    through one or both of its corners (the U has no other way round)."""
    p, q = np.asarray(p, float), np.asarray(q, float)
    c1, c2 = map(np.array, CORNERS)
    best = np.inf
    for path in ((p, q), (p, c1, q), (p, c2, q), (p, c1, c2, q), (p, c2, c1, q)):
        legs = list(itertools.pairwise(path))
        if not any(_crosses_wall(a, b) for a, b in legs):
            best = min(best, sum(float(np.linalg.norm(b - a)) for a, b in legs))
    return best


def episodes(run: str) -> tuple[str, np.ndarray]:
    """The newest checkpoint's name and one row per episode: (end step, length of the way from
    start to goal, success)."""
    ck, z = newest_replay(run)
    ag_next = z["buffer.next_observations.achieved_goal"][:, 0]
    ag = z["buffer.observations.achieved_goal"][:, 0]
    goal = z["buffer.observations.desired_goal"][:, 0]
    rows = [(s + n, way(ag[s], goal[s]),
             float(np.linalg.norm(ag_next[s + n - 1] - goal[s]) < RADIUS))
            for s, n in spans(z)]
    return ck, np.array(rows)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("runs", nargs="+")
    parser.add_argument("--window", type=int, default=100_000)
    args = parser.parse_args()
    heads = [f"{lo:g}-{hi:g}" for lo, hi in itertools.pairwise(BINS)]
    for run in args.runs:
        ck, rows = episodes(run)
        print(f"{Path(run).name} ({ck}, {len(rows)} episodes)")
        print("| steps | " + " | ".join(heads) + " |")
        print("| --- | " + " | ".join("---" for _ in heads) + " |")
        for lo in range(0, int(rows[:, 0].max()), args.window):
            r = rows[(rows[:, 0] > lo) & (rows[:, 0] <= lo + args.window)]
            cells = []
            for a, b in itertools.pairwise(BINS):
                m = (r[:, 1] >= a) & (r[:, 1] < b)
                cells.append(f"{r[m, 2].mean():.2f} ({int(m.sum())})" if m.any() else "")
            print(f"| {lo // 1000}k-{(lo + args.window) // 1000}k | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
