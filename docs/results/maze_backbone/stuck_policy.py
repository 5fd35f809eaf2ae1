"""Where a GSRL run's policy alone stops, and the critic's value of the target along the route.

    python docs/results/maze_backbone/stuck_policy.py EPISODES RUN_DIR [RUN_DIR ...]

For each finished run: EPISODES evaluation episodes of the final policy alone (deterministic, from
the run's evaluation start to its far target, no test-time planning), and the map's shortest
route from the start's cell to the target's cell on the run's final graph, with the critic's
value of the target at each route cell's representative state (``V``, -1-per-step convention).
Printed: per episode, whether it succeeded, where it ended and the route cell it ended
nearest to (its index along the route); the route's values and the hops along which they do
not rise.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from gsrl.evaluate import load_run
from gsrl.sb3.agents import value_function
from gsrl.sb3.her_update import sparse_reward_levels
from gsrl.video import run_graph_feed


def _episode(run, norm):  # type: ignore[no-untyped-def]
    """One deterministic episode: (success, achieved goals from start to end, target)."""
    env = run.eval_env
    obs = env.reset()
    raw = norm.get_original_obs() if norm is not None else obs
    path = [np.array(raw["achieved_goal"][0])]
    target = np.array(raw["desired_goal"][0])
    while True:
        action, _ = run.model.predict(obs, deterministic=True)
        obs, _, done, infos = env.step(action)
        if done[0]:
            path.append(np.array(infos[0]["terminal_observation"]["achieved_goal"]))
            return float(infos[0].get("is_success", 0.0)), np.array(path), target
        raw = norm.get_original_obs() if norm is not None else obs
        path.append(np.array(raw["achieved_goal"][0]))


def main(episodes: int, runs: list[str]) -> None:
    for run_dir in map(Path, runs):
        run = load_run(run_dir, episodes=episodes, plan=False)
        norm = getattr(run.model, "_vec_normalize_env", None)
        feed = run_graph_feed(run_dir)
        phi = feed.discretiser
        print(f"## {run_dir.name}\n")
        route = None
        for i in range(episodes):
            success, path, target = _episode(run, norm)
            if route is None:
                cells = feed.graph.shortest_path(int(phi(path[0])), int(phi(target)))
                if cells is None:
                    print("no route on the map\n")
                    break
                route = feed.graph.representatives(cells)
            nearest = int(np.argmin(np.linalg.norm(route[1] - path[-1], axis=1)))
            print(f"- episode {i}: success {success:.0f}; from {np.round(path[0], 1).tolist()} "
                  f"to {np.round(path[-1], 1).tolist()} (target {np.round(target, 1).tolist()}), "
                  f"nearest to route cell {nearest} of {len(route[1]) - 1}")
        if route is None:
            continue
        r_obs, r_ag = route
        levels = sparse_reward_levels(run.eval_env.envs[0])
        values = value_function(run.model, levels)(
            r_obs, r_ag, np.repeat(target.reshape(1, -1), len(r_ag), axis=0))
        falls = [i for i in range(len(r_ag) - 1) if values[i + 1] <= values[i]]
        print("\nV along the route: " + " ".join(f"{v:.1f}" for v in values))
        print(f"hops along which V does not rise: {falls}\n")


if __name__ == "__main__":
    main(int(sys.argv[1]), sys.argv[2:])
