"""Does the ant get past the block in training? Per window of env steps, from a run's replay.

    python docs/results/antmaze_u_obstacle_seed0/block.py RUN_DIR [RUN_DIR ...] [--window 100000]

Reads the newest checkpoint's replay and splits it into episodes as
``antmaze_anchor_schedule/moves.py`` does. Each position is placed along the U's centre line
(``waypoints.along_u``: 0 at the start ``(0, 0)``, 24 at the far goal ``(0, 8)``, the block at 12,
its faces at 11.5 and 12.5). Per window: the episodes; those in which the ant went past the
block (from below 11.5 to above 12.5 or back, beside the block: the U has no other way between
the two); the episodes whose start lies on one side of it and whose behaviour goal (as given,
before HER's relabelling) lies beyond the success radius on the other (below 11.5 and above
15, or above 12.5 and below 9: a goal closer to the block can be reached from the near side),
and their share that succeeded (last position within 2.5 of the goal).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE.parent / "antmaze_anchor_schedule"))
from moves import newest_replay, spans  # noqa: E402
from waypoints import along_u  # noqa: E402

RADIUS, LOW, HIGH = 2.5, 11.5, 12.5


def episodes(run: str) -> tuple[str, np.ndarray]:
    """The newest checkpoint's name and a row per episode: (end step, went past the block,
    start and goal on opposite sides, success)."""
    ck, z = newest_replay(run)
    ag = z["buffer.observations.achieved_goal"][:, 0]
    ag_next = z["buffer.next_observations.achieved_goal"][:, 0]
    goal = z["buffer.observations.desired_goal"][:, 0]
    rows = []
    for s, n in spans(z):
        at = np.array([along_u(p) for p in ag_next[s:s + n, :2].astype(np.float64)])
        past = bool(at.min() < LOW and at.max() > HIGH)
        start = along_u(ag[s, :2].astype(np.float64))
        aim = along_u(goal[s, :2].astype(np.float64))
        opposite = ((start < LOW and aim > HIGH + RADIUS)
                    or (start > HIGH and aim < LOW - RADIUS))
        success = float(np.linalg.norm(ag_next[s + n - 1] - goal[s]) < RADIUS)
        rows.append((s + n, past, opposite, success))
    return ck, np.array(rows, dtype=np.float64)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("runs", nargs="+")
    parser.add_argument("--window", type=int, default=100_000)
    args = parser.parse_args()
    for run in args.runs:
        ck, rows = episodes(run)
        print(f"{Path(run).name} ({ck}, {len(rows)} episodes)")
        print("| steps | episodes | past the block | start and goal on opposite sides | "
              "of those, succeeded | of the rest, succeeded |")
        print("| --- | --- | --- | --- | --- | --- |")
        for lo in range(0, int(rows[:, 0].max()), args.window):
            r = rows[(rows[:, 0] > lo) & (rows[:, 0] <= lo + args.window)]
            opp, rest = r[r[:, 2] == 1], r[r[:, 2] == 0]
            print(f"| {lo // 1000}k-{(lo + args.window) // 1000}k | {len(r)} | "
                  f"{int(r[:, 1].sum())} | {len(opp)} | "
                  f"{opp[:, 3].mean() if len(opp) else float('nan'):.2f} | "
                  f"{rest[:, 3].mean() if len(rest) else float('nan'):.2f} |")


if __name__ == "__main__":
    main()
