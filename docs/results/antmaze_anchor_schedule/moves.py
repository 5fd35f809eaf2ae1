"""How the ant moved in a run's training episodes, per window of env steps, from its replay.

    python docs/results/antmaze_anchor_schedule/moves.py RUN_DIR [RUN_DIR ...] [--window 50000]

Reads the newest checkpoint's replay (``arrays.npz``) and splits it into episodes by the
buffer's own ``ep_start`` / ``ep_length`` (so episodes that ended early, ``end_upside_down``,
count as they ran). Per window: episodes, mean length, the share that turned upside down at
some step (the torso's up axis pointing down, ``1 - 2 (qx^2 + qy^2) < 0``), the mean largest
distance of the torso from the episode's start, and the mean net x displacement (the way to the
far goal starts along +x).
"""

from __future__ import annotations

import argparse
import glob
from pathlib import Path
from typing import Any

import numpy as np


def newest_replay(run: str) -> tuple[str, Any]:
    """The newest checkpoint's name and its arrays (``arrays.npz``, loaded lazily)."""
    ck = sorted(glob.glob(f"{run}/checkpoints/step_*"))[-1]
    return Path(ck).name, np.load(f"{ck}/arrays.npz")


def spans(z: Any) -> list[tuple[int, int]]:
    """``(first row, length)`` of every stored episode, from the buffer's own episode index.
    Once the buffer is full its first rows hold the newest episode's tail and SB3 has zeroed
    the length of the episode it overwrote; the episodes are then those after it, oldest
    first (a row's index is its env step no longer)."""
    start, length = z["buffer.ep_start"][:, 0], z["buffer.ep_length"][:, 0]
    size, out, t = len(start), [], 0
    while t < size:
        if length[t] == 0:                          # not written, or partly overwritten
            ahead = np.flatnonzero(length[t:])
            if not len(ahead):
                break
            t += int(ahead[0])
        if start[t] + length[t] > size:             # the newest episode, wrapped round
            t = size if start[t] == t else int(start[t] + length[t] - size)
            continue
        out.append((int(start[t]), int(length[t])))
        t = int(start[t] + length[t])
    return out


def episodes(run: str) -> tuple[str, list[tuple[int, int]], np.ndarray, np.ndarray]:
    ck, z = newest_replay(run)
    obs = z["buffer.next_observations.observation"][:, 0]
    ag = z["buffer.next_observations.achieved_goal"][:, 0]
    return ck, spans(z), obs, ag


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("runs", nargs="+")
    parser.add_argument("--window", type=int, default=50_000)
    args = parser.parse_args()
    for run in args.runs:
        ck, spans, obs, ag = episodes(run)
        print(f"{Path(run).name} ({ck}, {len(spans)} episodes)")
        print("| steps | episodes | mean length | upside down | largest distance | net x |")
        print("| --- | --- | --- | --- | --- | --- |")
        for lo in range(0, spans[-1][0] + spans[-1][1], args.window):
            sel = [(s, n) for s, n in spans if lo <= s < lo + args.window]
            if not sel:
                continue
            flips, far, net = [], [], []
            for s, n in sel:
                o, g = obs[s:s + n], ag[s:s + n]
                flips.append(bool(np.any(1 - 2 * (o[:, 2] ** 2 + o[:, 3] ** 2) < 0)))
                far.append(float(np.linalg.norm(g - g[0], axis=1).max()))
                net.append(float(g[-1, 0] - g[0, 0]))
            print(f"| {lo // 1000}k-{(lo + args.window) // 1000}k | {len(sel)} | "
                  f"{np.mean([n for _, n in sel]):.0f} | {np.mean(flips):.2f} | "
                  f"{np.mean(far):.2f} | {np.mean(net):+.2f} |")


if __name__ == "__main__":
    main()
