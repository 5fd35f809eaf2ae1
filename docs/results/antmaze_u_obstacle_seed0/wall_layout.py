"""``waypoints.py`` on AntMaze-U-Obstacle with the block moved against the corridor's outer wall
(``x`` 9-10, one 3-wide gap), for comparison only: the env's block is in the corridor's middle.

    python docs/results/antmaze_u_obstacle_seed0/wall_layout.py RUN_DIR [waypoints.py options]

``RUN_DIR`` must be an ``AntMaze-U-Obstacle`` run (or a copy of an AntMaze-U run directory with
``env: AntMaze-U-Obstacle`` in its ``config.yaml``); the module's ``OBSTACLE`` is replaced before
the env is built, as ``gaps.py`` does.
"""

from __future__ import annotations

import sys
from pathlib import Path

from gaps import WALL_LAYOUT

import gsrl.envs.robotics.ant_maze as ant_maze

ant_maze.OBSTACLE = WALL_LAYOUT
sys.path.insert(0, str(Path(__file__).parent.parent / "antmaze_anchor_schedule"))
import waypoints  # noqa: E402

if __name__ == "__main__":
    sys.argv[0] = "waypoints.py"
    waypoints.main()
