"""Where the ant fits past the block: the ant's torso pushed up the connecting corridor with a
constant 10 N force (actions zero, 150 steps) from ``(x, 1)``, for ``x`` across the corridor;
the highest ``y`` it reaches (past the block: above 4.5).

    python docs/results/antmaze_u_obstacle_seed0/gaps.py

Two layouts: the env's block in the corridor's middle (``gsrl.envs.robotics.ant_maze.OBSTACLE``,
two 1.5-wide gaps), and, for comparison only, the same 1 x 1 block against the corridor's outer
wall (one 3-wide gap), made by replacing the module's ``OBSTACLE`` before the env is built.
``tests/test_robotics_envs.py::test_the_obstacle_stops_the_ant`` checks the first layout's
gap middles and the points 0.25 off them.
"""

from __future__ import annotations

import numpy as np

import gsrl.envs.robotics.ant_maze as ant_maze
from gsrl.envs.presets import make_env

WALL_LAYOUT = (9.0, 3.5, 10.0, 4.5)
"""The 1 x 1 block against the connecting corridor's outer wall (for comparison only)."""
LAYOUTS = {"the env's: centred, x 7.5-8.5": ant_maze.OBSTACLE,
           "against the outer wall, x 9-10": WALL_LAYOUT}
XS = np.arange(6.5, 9.76, 0.25)


def highest_y(x: float, force: float = 10.0, steps: int = 150) -> float:
    env = make_env("AntMaze-U-Obstacle")
    env.reset(seed=0, options={"start": (float(x), 1.0), "goal": (8.0, 8.0)})
    base = env.unwrapped
    base.data.xfrc_applied[base.model.body("torso").id, 1] = force
    best = -np.inf
    for _ in range(steps):
        obs, *_ = env.step(np.zeros(8))
        best = max(best, float(obs["achieved_goal"][1]))
    env.close()
    return best


def main() -> None:
    print("| block | " + " | ".join(f"x = {x:g}" for x in XS) + " |")
    print("| --- | " + " | ".join("---" for _ in XS) + " |")
    for label, rect in LAYOUTS.items():
        ant_maze.OBSTACLE = rect
        cells = []
        for x in XS:
            y = highest_y(x)
            cells.append(f"**{y:.1f}**" if y > rect[3] else f"{y:.1f}")
        print(f"| {label} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
