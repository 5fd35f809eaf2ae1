"""The map snapshot (Fig. 8): arrays taken from a hand-built graph feed, the ``.npz`` round
trip with plain arrays only, the maze geometry lookup, drawing from a synthetic snapshot and
``gsrl map``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from gsrl.cli import app
from gsrl.core.discretiser import UniformDiscretiser
from gsrl.core.graph import TransitionGraph
from gsrl.plotting import load_map, maze_geometry, plot_map, plot_run_maps
from gsrl.proposers.base import EnvGoalProposer, GoalProposer
from gsrl.proposers.graph_feed import GraphFeed
from gsrl.proposers.gsrl import EpisodeSnapshot
from gsrl.sb3.map_callback import map_arrays, map_path, save_map


def synthetic_snapshot(episode: int = 10, with_groups: bool = True) -> dict[str, np.ndarray]:
    """A hand-made snapshot of PointMaze-U: nodes along the U corridor, certainty growing
    towards the start, the far end on the boundary, three groups."""
    xs = np.concatenate([np.linspace(1, 13, 16), np.full(8, 13.0), np.linspace(13, 3, 10)])
    ys = np.concatenate([np.full(16, 2.5), np.linspace(3, 12, 8), np.full(10, 12.5)])
    n = xs.size
    nodes = np.arange(100, 100 + n, dtype=np.int64)
    certainty = np.clip(9 - np.arange(n) // 3, 0, 9).astype(np.int64)
    boundary = certainty < 9
    member = np.zeros((3, n), dtype=bool)
    if with_groups:
        b = np.flatnonzero(boundary)
        for k, part in enumerate(np.array_split(b, 3)):
            member[k, part] = True
        member[:, n - 1] = True  # s_last is in every group
    return {
        "env_id": np.array("PointMaze-U"), "proposer": np.array("gsrl" if with_groups else "her"),
        "episode": np.array(episode), "nodes": nodes, "node_ag": np.stack([xs, ys], axis=1),
        "certainty": certainty, "uncertainty": 9 - certainty, "boundary": boundary,
        "visits": np.ones(n, dtype=np.int64), "action_size": np.array(9),
        "edges": np.stack([nodes[:-1], nodes[1:]], axis=1),
        "group_member": member if with_groups else np.zeros((0, n), dtype=bool),
        "selected_group": np.array(2 if with_groups else -1),
        "s_last": np.array(nodes[-1]), "start": np.array(nodes[0]),
        "behaviour_goal": np.array([3.0, 12.5]) if with_groups else np.array([2.5, 12.5]),
        "target_goal": np.array([2.5, 12.5]),
        "disc_low": np.zeros(2), "disc_high": np.full(2, 15.0), "disc_bins": np.array([20, 20]),
    }


def _feed() -> GraphFeed:
    """Two short episodes on PointMaze-U's discretiser (K = 20, bins of 0.75)."""
    phi = UniformDiscretiser([0, 0], [15, 15], 20)
    feed = GraphFeed(phi, TransitionGraph("continuous", max_degree=9), discrete_actions=False)
    for path in ([(2.5, 2.5), (3.3, 2.5), (4.1, 2.6)], [(2.4, 2.5), (2.4, 3.3)]):
        pts = [np.array(p) for p in path]
        feed.start_episode({"observation": pts[0], "achieved_goal": pts[0]})
        for p in pts[1:]:
            feed.step(np.zeros(2), {"observation": p, "achieved_goal": p})
    feed.start_episode({"observation": np.array([2.5, 2.5]),
                        "achieved_goal": np.array([2.5, 2.5])})
    return feed


def test_map_arrays_of_a_hand_built_graph(tmp_path: Path) -> None:
    feed = _feed()
    g, phi = feed.graph, feed.discretiser
    start, s_last = phi(np.array([2.5, 2.5])), phi(np.array([2.4, 3.3]))
    assert feed.start_cell == start and feed.last_cell == s_last
    proposer = GoalProposer()
    proposer.name = "gsrl"
    boundary = g.boundary_array()
    groups = [np.array([boundary[0], s_last]), np.array([*boundary[1:], s_last])]
    proposer.snapshot = EpisodeSnapshot(start, boundary, groups, np.zeros((2, 9)), 1,  # type: ignore[attr-defined]
                                        np.array([2.5, 12.5]))
    proposer.behaviour_goal, proposer.target_goal = np.array([4.1, 2.6]), np.array([2.5, 12.5])
    arrays = map_arrays(feed, proposer, "PointMaze-U", episode=2)
    assert list(arrays["nodes"]) == list(g.nodes())
    assert arrays["nodes"].size == 4  # (2.5,2.5) (3.3,2.5) (4.1,2.6) (2.4,3.3): 4 cells
    assert {tuple(e) for e in arrays["edges"]} == {tuple(e) for e in g.edges()}
    assert list(arrays["certainty"]) == list(g.certainty_array(g.nodes()))
    assert list(arrays["boundary"]) == [c in set(boundary) for c in g.nodes()]
    assert arrays["group_member"].shape == (2, 4) and int(arrays["selected_group"]) == 1
    assert arrays["group_member"][:, list(g.nodes()).index(s_last)].all()
    assert int(arrays["s_last"]) == s_last and int(arrays["start"]) == start
    assert int(arrays["action_size"]) == 9 and list(arrays["disc_bins"]) == [20, 20]
    i = list(g.nodes()).index(phi(np.array([4.1, 2.6])))
    assert np.allclose(arrays["node_ag"][i], [4.1, 2.6])
    path = save_map(map_path(tmp_path, 2), arrays)
    assert path == tmp_path / "maps" / "episode_00002.npz"
    back = load_map(path)  # allow_pickle=False: plain arrays only
    assert str(back["env_id"]) == "PointMaze-U" and str(back["proposer"]) == "gsrl"
    assert np.array_equal(back["edges"], arrays["edges"])


def test_map_arrays_of_a_passive_graph_have_no_groups() -> None:
    proposer = EnvGoalProposer()
    arrays = map_arrays(_feed(), proposer, "PointMaze-U", episode=2)
    assert arrays["group_member"].shape == (0, 4) and int(arrays["selected_group"]) == -1
    assert np.isnan(arrays["behaviour_goal"]).all()  # nothing proposed yet
    assert str(arrays["proposer"]) == "her"


def test_maze_geometry_in_goal_coordinates() -> None:
    point = maze_geometry("PointMaze-U")
    assert point is not None
    assert point[0] == [(0.0, 5.0, 10.0, 10.0)] and point[1] == (0.0, 0.0, 15.0, 15.0)
    grid = maze_geometry("GridMaze-U")  # cell (x, y) is the unit square around goal (x, y)
    assert grid is not None
    assert grid[0] == [(-0.5, 4.5, 9.5, 9.5)] and grid[1] == (-0.5, -0.5, 14.5, 14.5)
    assert maze_geometry("NoSuchEnv-v0") is None


@pytest.mark.parametrize("with_groups", [True, False])
def test_map_drawn_from_a_synthetic_snapshot(tmp_path: Path, with_groups: bool) -> None:
    from test_plotting_sweep import assert_real_picture

    npz = tmp_path / "episode_00010.npz"
    np.savez(npz, **synthetic_snapshot(10, with_groups))
    out = plot_map(npz)
    assert out == tmp_path / "episode_00010.png"
    assert_real_picture(out)


def test_gsrl_map_draws_the_requested_episodes(tmp_path: Path) -> None:
    maps = tmp_path / "run" / "maps"
    maps.mkdir(parents=True)
    for n in (10, 50):
        np.savez(maps / f"episode_{n:05d}.npz", **synthetic_snapshot(n))
    result = CliRunner().invoke(app, ["map", str(tmp_path / "run"), "--episodes", "10,50"])
    assert result.exit_code == 0, result.stderr
    assert result.stdout.split() == [str(maps / "episode_00010.png"),
                                     str(maps / "episode_00050.png")]
    missing = CliRunner().invoke(app, ["map", str(tmp_path / "run"), "--episodes", "100"])
    assert missing.exit_code == 2
    assert "no map snapshot for episode(s) 100" in missing.stderr
    assert "saved episodes: 10, 50" in missing.stderr
    assert len(plot_run_maps(tmp_path / "run")) == 2  # default: every snapshot


def test_a_resumed_run_keeps_the_maps_it_took_before_its_checkpoint(tmp_path: Path) -> None:
    from gsrl.sb3.map_callback import MapSnapshotCallback, map_path

    for episode in (10, 50, 100):
        map_path(tmp_path, episode).parent.mkdir(exist_ok=True)
        map_path(tmp_path, episode).write_bytes(b"snapshot")
    callback = MapSnapshotCallback(None, None, tmp_path, (10, 50, 100), "PointMaze-U")
    callback.episodes = 60             # restored from a checkpoint taken after episode 60
    callback._on_training_start()
    assert sorted(p.name for p in (tmp_path / "maps").iterdir()) == [
        "episode_00010.npz", "episode_00050.npz"]
    callback.episodes = 0              # a fresh run over the same directory
    callback._on_training_start()
    assert list((tmp_path / "maps").iterdir()) == []
