"""GSRLProposer (Alg. 1 lines 3-4, 17-18) on hand-built graphs, with and without the parts
beyond the paper, and the graph feed through the env wrapper."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from gsrl.core.curriculum import HopCutoff
from gsrl.core.discretiser import UniformDiscretiser
from gsrl.core.graph import TransitionGraph
from gsrl.core.groups import N_GROUP_FEATURES
from gsrl.envs.presets import make_env
from gsrl.proposers.base import GoalProposer
from gsrl.proposers.graph_feed import GraphFeed
from gsrl.proposers.gsrl import GSRLProposer
from gsrl.proposers.parts import Part
from gsrl.proposers.parts.depth import Depth
from gsrl.proposers.parts.give_up import GiveUp
from gsrl.proposers.parts.last_candidate import LastOnBoundary
from gsrl.proposers.parts.reach import HopReach
from gsrl.proposers.parts.target_share import TargetShare
from gsrl.sb3.wrappers import BehaviourGoalWrapper
from gsrl.selector import GroupSelector
from maze_walks import FixedGoal, u_far_walked_feed

TARGET = np.array([14.5, 0.5], dtype=np.float32)
FAVOURITE = np.array([2.5, 0.5])


def _value(obs: np.ndarray, ag: np.ndarray, goals: np.ndarray) -> np.ndarray:
    """A fake critic: states near (2.5, 0.5) are worth most, whatever the goal."""
    assert obs.shape == ag.shape == goals.shape
    return -np.linalg.norm(ag - FAVOURITE, axis=1)


def _walk(feed: GraphFeed, points: list[tuple[float, float]]) -> None:
    feed.start_episode({"observation": np.array(points[0]), "achieved_goal": np.array(points[0])})
    for p in points[1:]:
        feed.step(np.zeros(2), {"observation": np.array(p), "achieved_goal": np.array(p)})


def _proposer(n_groups: int, parts: tuple[Part, ...] = ()) -> GSRLProposer:
    feed = GraphFeed(UniformDiscretiser([0, 0], [15, 15], 15),
                     TransitionGraph("continuous", max_degree=9), discrete_actions=False)
    proposer = GSRLProposer(feed, GroupSelector(N_GROUP_FEATURES, seed=0), "uncertain",
                            n_groups, selector_steps=1, parts=parts)
    proposer.set_value_function(_value)
    return proposer


def _reset_obs(point: tuple[float, float]) -> dict[str, np.ndarray]:
    p = np.array(point, np.float32)
    return {"observation": p, "achieved_goal": p.copy(), "desired_goal": TARGET}


def test_nogroup_goal_is_the_highest_value_boundary_state() -> None:
    proposer = _proposer(n_groups=1)
    _walk(proposer.feed, [(0.5 + x, 0.5) for x in range(6)])  # cells (0,0) .. (5,0)
    proposer.feed.start_episode(_reset_obs((0.5, 0.5)))
    goal = proposer.propose(_reset_obs((0.5, 0.5)))
    np.testing.assert_array_equal(goal, [2.5, 0.5])  # Eq. (4): argmax V over the boundary
    assert goal.dtype == np.float32
    assert proposer.stats["goal/group"] == 0.0


def test_goal_is_the_best_state_of_the_selected_group_and_s_last_is_in_every_group() -> None:
    proposer = _proposer(n_groups=3)
    _walk(proposer.feed, [(0.5 + x, 0.5) for x in range(6)])
    proposer.feed.start_episode(_reset_obs((0.5, 0.5)))
    goal = proposer.propose(_reset_obs((0.5, 0.5)))
    snap = proposer.snapshot
    assert snap is not None
    s_last = int(proposer.feed.discretiser(np.array([5.5, 0.5])))
    assert all(group[-1] == s_last for group in snap.groups)
    # a straight walk: every cell has out-degree 1 (uncertainty 8) but the last (uncertainty 9),
    # so C_1 = C_2 = {s_last} and C_3 holds the rest of the boundary
    assert [len(g) for g in snap.groups] == [1, 1, 6]
    expected = [5.5, 0.5] if snap.selected < 2 else [2.5, 0.5]
    np.testing.assert_array_equal(goal, expected)
    assert snap.features.shape == (3, N_GROUP_FEATURES)


def test_hindsight_label_of_the_previous_episode_trains_the_selector() -> None:
    proposer = _proposer(n_groups=3)
    _walk(proposer.feed, [(0.5 + x, 0.5) for x in range(6)])
    proposer.feed.start_episode(_reset_obs((0.5, 0.5)))
    proposer.propose(_reset_obs((0.5, 0.5)))
    selected = proposer.snapshot.selected
    # episode e walks up the left column; then episode e+1 starts
    _walk(proposer.feed, [(0.5, 0.5 + y) for y in range(5)])
    proposer.feed.start_episode(_reset_obs((0.5, 0.5)))
    proposer.propose(_reset_obs((0.5, 0.5)))
    # highest-value node of G^{e+1} is (2, 0); the path (0,0) -> (1,0) -> (2,0) meets episode
    # e's boundary first (walking back) at (2, 0), which only C_3 holds: label [0, 0, 1]
    assert proposer.selector.n_labels == 1
    np.testing.assert_array_equal(proposer.selector._ys[-1], [0, 0, 1])
    assert proposer.stats["goal/selector_hit"] == float(selected == 2)
    assert np.isfinite(proposer.stats["goal/selector_loss"])


class _Recorder(GoalProposer):
    def __init__(self, feed: GraphFeed) -> None:
        super().__init__()
        self.feed = feed
        self.edges_at_reset: list[int] = []

    def choose(self, observation):
        self.edges_at_reset.append(self.feed.graph.n_edges)
        return observation["desired_goal"]


def test_feed_holds_every_transition_of_the_episode_when_the_next_goal_is_chosen() -> None:
    feed = GraphFeed(UniformDiscretiser([0, 0], [15, 15], 20),
                     TransitionGraph("continuous", max_degree=25), discrete_actions=False)
    recorder = _Recorder(feed)
    env = BehaviourGoalWrapper(make_env("PointMaze-U"), recorder, feed)
    obs, _ = env.reset(seed=0)
    cells = [int(feed.discretiser(obs["achieved_goal"]))]
    rng = np.random.default_rng(0)
    truncated = False
    while not truncated:
        obs, _, _, truncated, _ = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        cells.append(int(feed.discretiser(obs["achieved_goal"])))
    env.reset()
    edges = set(itertools.pairwise(cells))
    assert feed.graph.n_nodes == len(set(cells))
    assert feed.graph.n_edges == len(edges)
    assert recorder.edges_at_reset == [0, len(edges)]  # the final transition is in G^{e+1}_0
    assert feed.last_cell == cells[-1]


def _dead_end_proposer(certainty: str, parts: tuple[Part, ...] = ()) -> GSRLProposer:
    """Cells (0..5, 0) walked once, then an episode spent at the dead end (2.5, 0.5), the cell
    the fake critic values most (the far-goal trap: high value, never leaves Def. 1's
    boundary, and it is ``s_last``)."""
    feed = GraphFeed(UniformDiscretiser([0, 0], [15, 15], 15),
                     TransitionGraph("continuous", max_degree=9,
                                     certainty=certainty),  # type: ignore[arg-type]
                     discrete_actions=False)
    proposer = GSRLProposer(feed, GroupSelector(N_GROUP_FEATURES, seed=0), "uncertain", 1,
                            selector_steps=1, parts=parts)
    proposer.set_value_function(_value)
    _walk(feed, [(0.5 + x, 0.5) for x in range(6)])
    _walk(feed, [(2.5, 0.5)] * 101)  # 100 self-loops at the dead end
    feed.start_episode(_reset_obs((0.5, 0.5)))
    return proposer


def test_the_paper_goal_is_the_dead_end_and_each_fix_moves_it() -> None:
    def goal(certainty: str, last: str) -> list[float]:
        parts = (LastOnBoundary(),) if last == "boundary" else ()
        p = _dead_end_proposer(certainty, parts)
        return p.propose(_reset_obs((0.5, 0.5))).tolist()

    # Eq. (4): V = 0 at the dead end, the highest
    assert goal("degree", "always") == [2.5, 0.5]
    # Good-Turing: successors {3: once, 2: 100 times} -> M = 1/101, round(9/101) = 0: off the
    # boundary, but still s_last and so a candidate of every group
    assert goal("good_turing", "always") == [2.5, 0.5]
    # ... and no longer a candidate with last=boundary: cells 1 and 3 (V = -1) tie, the
    # first in group order wins
    assert goal("good_turing", "boundary") == [1.5, 0.5]
    # Def. 1 keeps the dead end on the boundary (out-degree 2 of 9): last=boundary alone
    # changes nothing
    assert goal("degree", "boundary") == [2.5, 0.5]


def test_the_hop_cutoff_keeps_goals_near_the_start_on_the_graph() -> None:
    # the start (0.5, 0.5) is cell 0; cell x is x hops away along the walk. Radius 1: cells
    # 0 and 1; cell 1 (V = -1) beats cell 0 (V = -2) and the dead end (cell 2, 2 hops)
    p = _dead_end_proposer("degree", (HopReach(HopCutoff(initial=1, floor=1)),))
    assert p.propose(_reset_obs((0.5, 0.5))).tolist() == [1.5, 0.5]
    assert p.stats["goal/cutoff"] == -1.0
    assert p.stats["goal/reachable"] == pytest.approx(2 / 6)
    # radius 3: the dead end (V = 0) is in reach again
    p = _dead_end_proposer("degree", (HopReach(HopCutoff(initial=3)),))
    assert p.propose(_reset_obs((0.5, 0.5))).tolist() == [2.5, 0.5]


def test_the_hop_cutoff_learns_from_the_chosen_goals_only() -> None:
    reach = HopReach(HopCutoff(initial=1, floor=1, window=2))
    p = _dead_end_proposer("degree", (reach,))
    for reached_at in (5, 17):  # two reached goals: success 1.0 >= 0.7 widens the radius
        p.propose(_reset_obs((0.5, 0.5)))
        p.episode_end({"behaviour_goal_reached_at": reached_at})
    p.episode_end({"behaviour_goal_reached_at": -1})  # no goal chosen since: not recorded
    assert list(reach.cutoff.outcomes) == [1.0, 1.0]
    p.propose(_reset_obs((0.5, 0.5)))
    assert p.stats["goal/cutoff"] == -2.0                # ceil(1 * 1.5) = 2


def test_target_share_pursues_the_real_target_only_once_its_cell_is_known() -> None:
    share = TargetShare(0.5, seed=7)
    proposer = _proposer(n_groups=1, parts=(share,))
    _walk(proposer.feed, [(0.5 + x, 0.5) for x in range(6)])   # cells (0,0) .. (5,0)
    picks = []
    for _ in range(40):  # the target (14.5, 0.5) is in cell (14, 0): not a node yet
        proposer.feed.start_episode(_reset_obs((0.5, 0.5)))
        picks.append(proposer.propose(_reset_obs((0.5, 0.5))).tolist())
        assert proposer.stats["goal/target_known"] == 0.0
    assert picks == [[2.5, 0.5]] * 40                             # always Eq. (4)
    _walk(proposer.feed, [(5.5 + x, 0.5) for x in range(10)])  # on to cell (14, 0)
    draws = np.random.default_rng(7)   # no draw was made while the target was unknown
    for _ in range(200):
        proposer.feed.start_episode(_reset_obs((0.5, 0.5)))
        goal = proposer.propose(_reset_obs((0.5, 0.5)))
        pursued = bool(draws.random() < 0.5)                    # the same draws, replayed
        assert proposer.stats["goal/target_pursued"] == float(pursued)
        if pursued:
            np.testing.assert_array_equal(goal, TARGET)
            assert proposer.goal_cell is None                  # not a chosen cell's episode
        else:
            np.testing.assert_array_equal(goal, [2.5, 0.5])


def test_give_up_skips_a_goal_missed_k_times_in_a_row_until_it_is_reached() -> None:
    give_up = GiveUp(2)
    proposer = _proposer(n_groups=1, parts=(give_up,))
    _walk(proposer.feed, [(0.5 + x, 0.5) for x in range(6)])   # cells (0,0) .. (5,0)
    cell = proposer.feed.discretiser

    def episode(reached: bool) -> list[float]:
        proposer.feed.start_episode(_reset_obs((0.5, 0.5)))
        goal = proposer.propose(_reset_obs((0.5, 0.5))).tolist()
        proposer.episode_end({"behaviour_goal_reached_at": 5 if reached else -1})
        return goal

    # V peaks at (2.5, 0.5): chosen, missed twice, then the next best (1.5 or 3.5: V = -1,
    # the first in boundary order is (1, 0)), which is missed twice as well, and so on
    assert episode(False) == [2.5, 0.5]
    assert episode(False) == [2.5, 0.5]
    assert give_up.misses == {int(cell(np.array([2.5, 0.5]))): 2}
    assert episode(False) == [1.5, 0.5]
    assert proposer.stats["goal/given_up"] == 1.0
    assert episode(True) == [1.5, 0.5]          # reached: its count is cleared
    assert int(cell(np.array([1.5, 0.5]))) not in give_up.misses
    assert episode(False) == [1.5, 0.5]
    # with its count cleared (what reaching it does), the best cell is chosen again
    give_up.misses[int(cell(np.array([2.5, 0.5])))] = 0
    assert episode(True) == [2.5, 0.5]
    assert give_up.misses == {int(cell(np.array([1.5, 0.5]))): 1}


def test_depth_moves_the_goal_from_the_valued_dead_end_to_the_deep_frontier() -> None:
    """The S-Far trap in one corridor: the fake critic values (2.5, 0.5) most (the cell under
    the wall, 2 hops from the start (0, 0)); the corridor goes on to (9, 0), 9 hops deep."""
    def goal(depth: float) -> tuple[list[float], float | None]:
        feed = GraphFeed(UniformDiscretiser([0, 0], [15, 15], 15),
                         TransitionGraph("continuous", max_degree=9), discrete_actions=False)
        parts = (Depth(depth),) if depth > 0 else ()
        proposer = GSRLProposer(feed, GroupSelector(N_GROUP_FEATURES, seed=0), "uncertain",
                                1, selector_steps=1, parts=parts)
        proposer.set_value_function(_value)
        _walk(feed, [(0.5 + x, 0.5) for x in range(10)])      # cells (0,0) .. (9,0), once
        feed.start_episode(_reset_obs((0.5, 0.5)))
        g = proposer.propose(_reset_obs((0.5, 0.5))).tolist()
        return g, proposer.stats.get("goal/depth")

    # Eq. (4): V = -|x - 2.5| peaks at (2.5, 0.5), no depth logged
    assert goal(0.0) == ([2.5, 0.5], None)
    # weight 2: score of cell x = -|x - 2| + 2x: 4 at x = 2, 2x - (x - 2) = x + 2 beyond,
    # the most at the deepest cell x = 9 (11)
    assert goal(2.0) == ([9.5, 0.5], 9.0)
    # weight 0.5: -|x - 2| + x / 2 = 1 at x = 2, 2 - x / 2 beyond (0.5 at x = 3): the value
    # still wins
    assert goal(0.5) == ([2.5, 0.5], 2.0)


def test_the_waypoint_wrapper_shows_the_route_and_rewards_the_waypoint() -> None:
    from gsrl.sb3.wrappers import WaypointWrapper

    feed = GraphFeed(UniformDiscretiser([0, 0], [15, 15], 15),
                     TransitionGraph("continuous", max_degree=9), discrete_actions=False)
    far = np.array([2.5, 12.5])                      # the U's far end, behind the wall
    base = make_env("PointMaze-U-Far")
    env = WaypointWrapper(BehaviourGoalWrapper(base, FixedGoal(far), feed), feed, hops=4)
    start = base.reset(seed=0)[0]["achieved_goal"].astype(np.float64)
    # a recorded walk around the U: along y = 2.5, up x = 12.5, back along y = 12.5
    route = [start] + [np.array([x + 0.5, 2.5]) for x in range(int(start[0]) + 1, 13)] \
        + [np.array([12.5, y + 0.5]) for y in range(3, 13)] \
        + [np.array([x + 0.5, 12.5]) for x in range(11, 1, -1)]
    _walk(feed, [tuple(p) for p in route])
    obs, _ = env.reset(seed=0)
    s0 = int(feed.discretiser(obs["achieved_goal"]))
    hops = feed.graph.bfs_hops_to(int(feed.discretiser(far)))
    waypoint = env.route.aim
    assert waypoint is not None and hops[s0] - hops[waypoint] == 4    # 4 hops down the U
    np.testing.assert_allclose(obs["desired_goal"], feed.graph.representative_goal(waypoint),
                               rtol=0, atol=1e-6)
    obs2, reward, _, _, info = env.step(np.zeros(2, np.float32))
    assert reward == float(base.unwrapped.compute_reward(obs2["achieved_goal"],
                                                          obs["desired_goal"], info))
    assert reward == -1.0 and info["is_success"] == 0.0             # judged on the far goal
    # at the far end itself the goal is the behaviour goal (within 4 hops)
    env.route.start(int(feed.discretiser(far)), int(feed.discretiser(far)))
    assert env.route.aim is None


def test_waypoints_only_on_exploration_episodes_with_to_target_false() -> None:
    """gsrl.waypoints_to_target=false: an episode that pursues the real target shows the
    target itself; the same far goal that is *not* the target gets its waypoint."""
    from gsrl.sb3.wrappers import WaypointWrapper

    feed = GraphFeed(UniformDiscretiser([0, 0], [15, 15], 15),
                     TransitionGraph("continuous", max_degree=9), discrete_actions=False)
    base = make_env("PointMaze-U-Far")
    target = base.reset(seed=0)[0]["desired_goal"].astype(np.float64)
    start = base.reset(seed=0)[0]["achieved_goal"].astype(np.float64)
    route = [start] + [np.array([x + 0.5, 2.5]) for x in range(int(start[0]) + 1, 13)] \
        + [np.array([12.5, y + 0.5]) for y in range(3, 13)] \
        + [np.array([x + 0.5, 12.5]) for x in range(11, 1, -1)]
    _walk(feed, [tuple(p) for p in route])
    assert int(feed.discretiser(target)) in feed.graph        # the target is on the map
    behaviour = BehaviourGoalWrapper(make_env("PointMaze-U-Far"), FixedGoal(target), feed)
    pursue = WaypointWrapper(behaviour, feed, hops=4, to_target=False, behaviour=behaviour)
    obs, _ = pursue.reset(seed=0)
    assert behaviour.pursues_target and pursue.route.aim is None
    np.testing.assert_allclose(obs["desired_goal"], target, rtol=0, atol=1e-6)
    near_target = target + np.array([0.1, 0.0])               # same cell, not the target
    behaviour = BehaviourGoalWrapper(make_env("PointMaze-U-Far"), FixedGoal(near_target), feed)
    explore = WaypointWrapper(behaviour, feed, hops=4, to_target=False, behaviour=behaviour)
    obs, _ = explore.reset(seed=0)
    assert not behaviour.pursues_target and explore.route.aim is not None
    assert not np.allclose(obs["desired_goal"], near_target)
    with pytest.raises(ValueError, match="behaviour"):
        WaypointWrapper(behaviour, feed, hops=4, to_target=False)


def test_a_waypoint_not_reached_within_the_patience_ends_the_route() -> None:
    """gsrl.eval_waypoint_patience=3: an agent that stands still keeps its waypoint for 2
    steps, and from the 3rd on sees the goal itself for the rest of the episode."""
    from gsrl.sb3.wrappers import WaypointWrapper

    feed = GraphFeed(UniformDiscretiser([0, 0], [15, 15], 15),
                     TransitionGraph("continuous", max_degree=9), discrete_actions=False)
    base = make_env("PointMaze-U-Far")
    first = base.reset(seed=0)[0]
    target, start = first["desired_goal"].copy(), first["achieved_goal"].astype(np.float64)
    route = [start] + [np.array([x + 0.5, 2.5]) for x in range(int(start[0]) + 1, 13)] \
        + [np.array([12.5, y + 0.5]) for y in range(3, 13)] \
        + [np.array([x + 0.5, 12.5]) for x in range(11, 1, -1)]
    _walk(feed, [tuple(p) for p in route])
    env = WaypointWrapper(make_env("PointMaze-U-Far"), feed, hops=4, relabel_reward=False,
                          patience=3)
    obs, _ = env.reset(seed=0)
    waypoint = obs["desired_goal"].copy()
    assert not np.allclose(waypoint, target)
    seen = [env.step(np.zeros(2, np.float32))[0]["desired_goal"] for _ in range(4)]
    assert [bool(np.allclose(g, waypoint)) for g in seen] == [True, True, False, False]
    assert all(np.allclose(g, target) for g in seen[2:])
    env.reset(seed=0)                                   # a new episode plans again
    assert env.route.aim is not None


def test_waypoint_reach_hands_out_fixed_waypoints_each_passed_near_it() -> None:
    """gsrl.waypoint_reach=0.2 on U-Far's walked graph (4 hops apart): a point steered at what
    it is shown sees the walk's cells every 4 hops from the first waypoint, in order, then the
    target; each changes only once the point is within 0.2 of it (the graph rule changes it
    on entering its cell, 0.22-0.47 away here)."""
    from gsrl.sb3.wrappers import WaypointWrapper

    start = make_env("PointMaze-U-Far").reset(seed=0)[0]["achieved_goal"]   # in cell (2, 2)
    feed = u_far_walked_feed(start.astype(np.float64))
    env = WaypointWrapper(make_env("PointMaze-U-Far"), feed, hops=4, relabel_reward=False,
                          reach=0.2)
    obs, _ = env.reset(seed=0)
    shown, near_when_changed, near_when_kept = [obs["desired_goal"].copy()], [], []
    for _ in range(150):                                   # at 0.3 per step
        aim = obs["desired_goal"].copy()
        way = aim - obs["achieved_goal"]
        obs, *_ = env.step((0.3 * way / max(float(np.linalg.norm(way)), 0.3)).astype(np.float32))
        near = float(np.linalg.norm(obs["achieved_goal"] - aim)) <= 0.2
        if np.allclose(obs["desired_goal"], aim):
            if len(shown) < 8:                             # kept a waypoint, not the target
                near_when_kept.append(near)
        else:
            near_when_changed.append(near)
            shown.append(obs["desired_goal"].copy())
    expected = [(6.5, 2.5), (10.5, 2.5), (12.5, 4.5), (12.5, 8.5), (12.5, 12.5), (8.5, 12.5),
                (4.5, 12.5), (2.5, 12.5)]                  # the last: the target itself
    np.testing.assert_allclose(shown, expected)
    assert all(near_when_changed) and len(near_when_changed) == 7
    assert near_when_kept and not any(near_when_kept)   # a waypoint kept: not yet near it
    with pytest.raises(ValueError, match="reach"):
        WaypointWrapper(make_env("PointMaze-U-Far"), feed, hops=4, relabel_reward=False,
                        reach=float("nan"))
