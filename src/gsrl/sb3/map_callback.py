"""Save the map (graph, boundary, groups, goal) at chosen training episodes, for Fig. 8 plots.

When the ``n``-th training episode ends and ``n`` is one of ``map_episodes``, the callback
writes ``RUN_DIR/maps/episode_{n:05d}.npz``. SB3's VecEnv resets the env inside the final
``step()`` of an episode, before callbacks run, so at that moment the graph holds every
transition of episodes ``1..n`` plus the start state of episode ``n + 1``, and the proposer has
already divided the boundary and chosen the goal **of episode n + 1** (Alg. 1 lines 3-4): the
snapshot is ``G^{n+1}_0`` with the groups and the behaviour goal it led to.

The file holds plain numpy arrays only (``np.load(..., allow_pickle=False)`` reads it), so
plotting code never needs agent code:

============== ============ =============================================================
key            shape        meaning
============== ============ =============================================================
env_id         ``()`` str   the env id (for the maze walls)
proposer       ``()`` str   proposer name (``gsrl``, ``her``, ...)
episode        ``()`` int   ``n``: episodes finished
nodes          ``(V,)``     node cell ids, insertion order
node_ag        ``(V, d)``   each node's representative achieved goal (NaN: none stored)
certainty      ``(V,)``     ``cert(s)`` (Def. 1)
uncertainty    ``(V,)``     ``max(|A| - cert(s), 0)``
boundary       ``(V,)``     bool: node is on the boundary ``dG``
visits         ``(V,)``     visit counts
action_size    ``()`` int   ``|A|`` of Def. 1
edges          ``(E, 2)``   directed edges as ``(u, v)`` cell-id pairs
group_member   ``(N, V)``   bool: node is in group ``C_k`` of episode ``n + 1`` (``N = 0``:
                            the proposer has no groups, e.g. HER's passive graph)
selected_group ``()`` int   the group the selector chose (-1: none)
s_last         ``()`` int   cell of the final state of episode ``n`` (-1: none)
start          ``()`` int   start cell of episode ``n + 1`` (-1: none)
behaviour_goal ``(d,)``     the goal episode ``n + 1`` is played with (NaN: none)
target_goal    ``(d,)``     the env's real target of episode ``n + 1`` (NaN: none)
recent_goals   ``(k, d)``   the last ``k`` <= 20 behaviour goals, oldest first, episode
                            ``n + 1``'s last
disc_low       ``(d,)``     discretiser lower bounds
disc_high      ``(d,)``     discretiser upper bounds
disc_bins      ``(d,)``     discretiser bins per dimension
============== ============ =============================================================
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from gsrl.proposers.base import GoalProposer
from gsrl.proposers.graph_feed import GraphFeed
from gsrl.proposers.gsrl import EpisodeSnapshot


def map_path(run_dir: str | Path, episode: int) -> Path:
    """``RUN_DIR/maps/episode_{n:05d}.npz``."""
    return Path(run_dir) / "maps" / f"episode_{episode:05d}.npz"


def map_arrays(feed: GraphFeed, proposer: GoalProposer | None, env_id: str,
               episode: int) -> dict[str, np.ndarray]:
    """The arrays of one map snapshot (see the module docstring), from the live objects.

    :param feed: the run's graph feed (GSRL's map or HER's passive graph)
    :param proposer: the run's goal proposer; its ``snapshot`` (GSRL) gives the groups
    :param env_id: the env id, stored for the plot's maze walls
    :param episode: episodes finished so far
    """
    graph, phi = feed.graph, feed.discretiser
    nodes = graph.nodes()
    d = phi.dim
    if nodes.size and graph.has_representative(nodes).any():
        node_ag = np.asarray(graph.representatives(nodes)[1], dtype=np.float64)
    else:
        node_ag = np.full((nodes.size, d), np.nan)
    snapshot = getattr(proposer, "snapshot", None)
    if isinstance(snapshot, EpisodeSnapshot):
        member = np.stack([np.isin(nodes, g) for g in snapshot.groups]) if snapshot.groups \
            else np.zeros((0, nodes.size), dtype=bool)
        selected = int(snapshot.selected)
    else:
        member, selected = np.zeros((0, nodes.size), dtype=bool), -1

    def goal(value: np.ndarray | None) -> np.ndarray:
        if value is None:
            return np.full(d, np.nan)
        return np.asarray(value, dtype=np.float64).reshape(-1)

    boundary = graph.boundary_array()
    return {
        "env_id": np.array(env_id),
        "proposer": np.array(getattr(proposer, "name", "") if proposer is not None else ""),
        "episode": np.array(int(episode)),
        "nodes": nodes.astype(np.int64),
        "node_ag": node_ag,
        "certainty": graph.certainty_array(nodes).astype(np.int64),
        "uncertainty": graph.uncertainty_array(nodes).astype(np.int64),
        "boundary": np.isin(nodes, boundary),
        "visits": graph.visit_counts(nodes).astype(np.int64),
        "action_size": np.array(int(graph.action_space_size)),
        "edges": graph.edges().astype(np.int64).reshape(-1, 2),
        "group_member": member.astype(bool),
        "selected_group": np.array(selected),
        "s_last": np.array(-1 if feed.last_cell is None else int(feed.last_cell)),
        "start": np.array(-1 if feed.start_cell is None else int(feed.start_cell)),
        "behaviour_goal": goal(getattr(proposer, "behaviour_goal", None)),
        "target_goal": goal(getattr(proposer, "target_goal", None)),
        "recent_goals": np.asarray(list(feed.recent_goals), dtype=np.float64).reshape(-1, d),
        "disc_low": np.asarray(phi.low, dtype=np.float64),
        "disc_high": np.asarray(phi.high, dtype=np.float64),
        "disc_bins": np.asarray(phi.bins, dtype=np.int64).reshape(-1),
    }


def save_map(path: str | Path, arrays: dict[str, np.ndarray]) -> Path:
    """Write ``arrays`` as a compressed ``.npz`` (parent directories created)."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out, **arrays)  # type: ignore[arg-type]
    return out


class MapSnapshotCallback(BaseCallback):
    """Write a map snapshot when the training-episode count reaches one of ``episodes``.

    :param feed: the run's graph feed (``None``: the callback does nothing)
    :param proposer: the run's goal proposer (groups and behaviour goal, if it has them)
    :param run_dir: the run directory; snapshots go to ``run_dir/maps/``
    :param episodes: episode counts to save at, e.g. ``(10, 50, 100)``
    :param env_id: stored in each snapshot, for the maze walls
    """

    def __init__(self, feed: GraphFeed | None, proposer: GoalProposer | None,
                 run_dir: str | Path, episodes: Iterable[int], env_id: str) -> None:
        super().__init__()
        self.feed = feed
        self.proposer = proposer
        self.run_dir = Path(run_dir)
        self.episodes_to_save = frozenset(int(e) for e in episodes)
        self.env_id = env_id
        self.episodes = 0
        self.saved: list[Path] = []

    def _on_training_start(self) -> None:
        # a fresh run (0 episodes) drops every stale snapshot of an overwritten run; a resumed
        # one (its episode count restored from the checkpoint) keeps those it had taken and
        # drops only the ones taken after that checkpoint, which it will take again
        for old in (self.run_dir / "maps").glob("episode_*.npz"):
            try:
                taken_at = int(old.stem.split("_")[1])
            except (IndexError, ValueError):
                continue
            if taken_at > self.episodes:
                old.unlink()

    def _on_step(self) -> bool:
        if self.feed is None:
            return True
        for _ in np.flatnonzero(self.locals["dones"]):
            self.episodes += 1
            if self.episodes in self.episodes_to_save:
                arrays = map_arrays(self.feed, self.proposer, self.env_id, self.episodes)
                self.saved.append(save_map(map_path(self.run_dir, self.episodes), arrays))
        return True
