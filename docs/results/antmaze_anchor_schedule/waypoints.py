"""Does a run's ant reach AntMaze-U's far goal when it is given waypoints round the wall? The
policy of a run's newest checkpoint on the evaluation task, with and without them.

    python docs/results/antmaze_anchor_schedule/waypoints.py RUN_DIR [--episodes 10] [--switch 1.0]

The evaluation env of the run's config (start ``(0, 0)``, goal ``(0, 8)``, 500 steps, success
within 2.5 at the last step), the checkpoint's actor and input normaliser, deterministic actions.
"Alone": the policy is given the real goal every step, as the run's evaluations do. "Waypoints":
it is given the corridors' centres ``(4, 0), (8, 0), (8, 4), (8, 8), (4, 8)`` one after the other,
each until the ant is within ``--switch`` of it, then the real goal. The waypoints are ours,
not any method's planner: they say whether the policy's walking would carry it round the U if
something told it the way. "The map's waypoints, patience P": GSRL's test-time planner
(``gsrl.eval_waypoints``, :class:`gsrl.sb3.wrappers.WaypointWrapper`) on the checkpoint's
transition graph (GSRL's map, or HER's passive one), ``gsrl.waypoint_hops`` hops apart, each
given up after P steps without reaching it (``gsrl.eval_waypoint_patience``; 0 = never), along
the fewest hops or, with ``--clearance C``, the map's cheapest way with a cell along a wall
costing up to ``C`` extra hops (``gsrl.route_clearance``), its surroundings counted within
``--radius`` cells (``gsrl.route_clearance_radius``); with ``--reach D`` each of the map's
waypoints is fixed and passed within ``D`` of it, the next ``hops`` further along the route
(``gsrl.waypoint_reach``; 0: the graph rule). ``--route X,Y ...`` gives hand waypoints of your own
instead of the corridors' centres. With ``--where``, a second table says how far
along the U the episodes ended: the final position projected on the corridors' centre line
``(0, 0) - (8, 0) - (8, 8) - (0, 8)`` (24 long; the far goal at 24, AntMaze-U-Obstacle's block at
12), and the share of episodes ending past its middle.
"""

from __future__ import annotations

import argparse
from itertools import pairwise
from pathlib import Path

import numpy as np

from gsrl.config import GSRL_DEFAULTS
from gsrl.envs.presets import make_env
from gsrl.envs.robotics.ant_maze import FAR_GOAL
from gsrl.evaluate import load_run
from gsrl.sb3.checkpoint import list_checkpoints
from gsrl.sb3.normalize import find_normaliser
from gsrl.sb3.wrappers import WaypointWrapper
from gsrl.train import episode_length
from gsrl.video import run_graph_feed

ROUTE = ((4.0, 0.0), (8.0, 0.0), (8.0, 4.0), (8.0, 8.0), (4.0, 8.0))
CENTRE_LINE = np.array([(0.0, 0.0), (8.0, 0.0), (8.0, 8.0), (0.0, 8.0)])


def along_u(xy: np.ndarray) -> float:
    """How far along :data:`CENTRE_LINE` the point nearest to ``xy`` lies (0 at the start)."""
    best, done = (np.inf, 0.0), 0.0
    for a, b in pairwise(CENTRE_LINE):
        length = float(np.linalg.norm(b - a))
        t = float(np.clip(np.dot(xy - a, b - a) / length ** 2, 0.0, 1.0))
        gap = float(np.linalg.norm(xy - (a + t * (b - a))))
        if gap < best[0]:
            best = (gap, done + t * length)
        done += length
    return best[1]


def load_policy(run: str):
    """The run's policy and input normaliser from its newest checkpoint (``gsrl eval
    --checkpoint``); returns (checkpoint name, config, model, normaliser or None)."""
    loaded = load_run(run, plan=False, checkpoint=True)
    name = list_checkpoints(Path(run))[-1].name
    return name, loaded.config, loaded.model, find_normaliser(loaded.eval_env)


def play(config, model, norm, seed: int, route: tuple[tuple[float, float], ...],
         switch: float, planner=None) -> tuple[bool, float, int, float]:
    """One evaluation episode; returns (success, final distance to the goal, waypoints passed,
    final position along the U: :func:`along_u`).
    ``planner``: an env wrapper that gives the waypoints instead of ``route``."""
    env = make_env(config.env, evaluation=True, **episode_length(config, evaluation=True))
    if planner is not None:
        env = planner(env)
    obs, _ = env.reset(seed=seed)
    goal = np.asarray(FAR_GOAL, dtype=np.float64)
    todo = [np.array(w) for w in route]
    passed, info, done = 0, {}, False
    while not done:
        while todo and np.linalg.norm(obs["achieved_goal"] - todo[0]) < switch:
            todo.pop(0)
            passed += 1
        given = {k: v[None] for k, v in obs.items()}
        if planner is None:
            given["desired_goal"] = (todo[0] if todo else goal)[None].astype(np.float32)
        if norm is not None:
            given = norm.normalize_obs(given)
        action, _ = model.predict(given, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action[0])
        done = terminated or truncated
    env.close()
    distance = float(np.linalg.norm(obs["achieved_goal"] - goal))
    return (bool(info.get("is_success", False)), distance, passed,
            along_u(np.asarray(obs["achieved_goal"], dtype=np.float64)[:2]))


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("run")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--switch", type=float, default=1.0)
    parser.add_argument("--patience", type=int, nargs="*", default=[25, 100, 0])
    parser.add_argument("--hops", type=int, nargs="*", default=[],
                        help="waypoint spacings to try (default: the run's gsrl.waypoint_hops)")
    parser.add_argument("--clearance", type=float, nargs="*", default=[0.0],
                        help="route clearances to try (gsrl.route_clearance; 0: fewest hops)")
    parser.add_argument("--radius", type=int, nargs="*", default=[1],
                        help="clearance radii to try, in cells (gsrl.route_clearance_radius)")
    parser.add_argument("--reach", type=float, nargs="*", default=[0.0],
                        help="waypoint reaches to try (gsrl.waypoint_reach; 0: the graph rule)")
    parser.add_argument("--seed", type=int, default=1000, help="first episode's seed")
    parser.add_argument("--map-only", action="store_true",
                        help="only the map's waypoints (not the goal alone and the hand route)")
    parser.add_argument("--route", nargs="*", default=None, metavar="X,Y",
                        help="hand waypoints instead of the corridors' centres (e.g. a way "
                             "round AntMaze-U-Obstacle's block)")
    parser.add_argument("--where", action="store_true",
                        help="also a table of how far along the U the episodes ended")
    args = parser.parse_args()
    name, config, model, norm = load_policy(args.run)
    feed = run_graph_feed(args.run)
    spacings = args.hops or [config.gsrl.waypoint_hops or GSRL_DEFAULTS["waypoint_hops"]]
    print(f"{Path(args.run).name} ({name}), {args.episodes} episodes, switch {args.switch}, "
          f"map of {len(feed.graph)} nodes")
    print("| given | success | final distance to the goal (mean) | hand waypoints passed (mean) |")
    print("| --- | --- | --- | --- |")
    rows = [] if args.map_only else [("the goal alone", (), None)]
    if args.route is not None:
        route = tuple(tuple(float(v) for v in w.split(",")) for w in args.route)
        rows.append(("hand waypoints " + " ".join(args.route), route, None))
    elif not args.map_only and not config.env.endswith("Obstacle"):   # ROUTE crosses the block
        rows.append(("hand waypoints round the wall", ROUTE, None))
    settings = [(c, r) for c in args.clearance for r in (args.radius if c else [1])]
    rows += [(f"the map's waypoints, {h} hops apart, patience {p}"
              + (f", clearance {c:g} within {r}" if c else "")
              + (f", each passed within {d:g}" if d else ""), (),
              lambda env, h=h, p=p, c=c, r=r, d=d: WaypointWrapper(
                  env, feed, h, relabel_reward=False, patience=p, clearance=c, radius=r,
                  reach=d))
             for d in args.reach for c, r in settings for h in spacings for p in args.patience]
    where = []
    for label, route, planner in rows:
        out = [play(config, model, norm, args.seed + e, route, args.switch, planner)
               for e in range(args.episodes)]
        passed = f"{np.mean([o[2] for o in out]):.1f}" if route else ""
        print(f"| {label} | {np.mean([o[0] for o in out]):.2f} | "
              f"{np.mean([o[1] for o in out]):.2f} | {passed} |")
        where.append((label, np.array([o[3] for o in out])))
    if args.where:
        length = float(along_u(CENTRE_LINE[-1]))
        print(f"\n| given | final position along the U (of {length:g}): mean | median | "
              "ending past the middle | each episode |")
        print("| --- | --- | --- | --- | --- |")
        for label, at in where:
            print(f"| {label} | {at.mean():.1f} | {np.median(at):.1f} | "
                  f"{np.mean(at > length / 2):.2f} | {' '.join(f'{a:.0f}' for a in at)} |")


if __name__ == "__main__":
    main()
