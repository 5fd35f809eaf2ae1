"""RelatedHerReplayBuffer (Eq. 7): the episode index follows SB3's circular buffer, and
batches come from episodes touching N^1 of the anchor cells, relabelled by HER as usual."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium import spaces
from stable_baselines3.common.vec_env import DummyVecEnv

from gsrl.core.discretiser import UniformDiscretiser
from gsrl.core.graph import TransitionGraph
from gsrl.envs.presets import make_env
from gsrl.proposers.graph_feed import GraphFeed
from gsrl.sb3.buffers import RelatedHerReplayBuffer

EP_LEN = 10
SPACE = spaces.Dict({
    # observation = (episode id, t): lets a test trace every sampled transition to its episode
    "observation": spaces.Box(-1, 1000, (2,), np.float32),
    "achieved_goal": spaces.Box(0, 15, (2,), np.float32),
    "desired_goal": spaces.Box(0, 15, (2,), np.float32),
})


def _feed() -> GraphFeed:
    phi = UniformDiscretiser([0, 0], [15, 15], 15)  # unit cells
    return GraphFeed(phi, TransitionGraph("continuous", max_degree=9), discrete_actions=False)


def _path(episode: int) -> np.ndarray:
    """Episode k walks right along row y = (k % 3) * 5 + 0.5; rows repeat every 3 episodes."""
    y = (episode % 3) * 5 + 0.5
    return np.array([[0.5 + t, y] for t in range(EP_LEN + 1)], dtype=np.float32)


def _obs(episode: int, t: int, ag: np.ndarray) -> dict[str, np.ndarray]:
    return {"observation": np.array([[episode, t]], np.float32), "achieved_goal": ag[None],
            "desired_goal": np.array([[14.5, 14.5]], np.float32)}


def _fill(buffer: RelatedHerReplayBuffer, feed: GraphFeed, episodes: range) -> None:
    for e in episodes:
        path = _path(e)
        feed.start_episode({"observation": np.array([e, 0.0]), "achieved_goal": path[0]})
        for t in range(EP_LEN):
            nxt = _obs(e, t + 1, path[t + 1])
            feed.step(np.zeros(2), {"observation": nxt["observation"][0],
                                    "achieved_goal": path[t + 1]})
            done = np.array([t == EP_LEN - 1])
            buffer.add(_obs(e, t, path[t]), nxt, np.zeros((1, 2), np.float32),
                       np.array([-1.0]), done, [{}])


def _buffer(feed: GraphFeed, capacity_episodes: int, **kwargs) -> RelatedHerReplayBuffer:
    env = DummyVecEnv([lambda: make_env("PointMaze-U")])
    return RelatedHerReplayBuffer(capacity_episodes * EP_LEN, SPACE, spaces.Box(-1, 1, (2,)),
                                  env, device="cpu", feed=feed, **kwargs)


def _sampled_episodes(buffer: RelatedHerReplayBuffer, n: int = 40) -> np.ndarray:
    ids = [buffer.sample(64).observations["observation"][:, 0].numpy() for _ in range(n)]
    return np.unique(np.concatenate(ids)).astype(int)


def test_related_batches_come_from_episodes_touching_the_anchor_neighbourhood() -> None:
    feed = _feed()
    buffer = _buffer(feed, capacity_episodes=10, related_fraction=1.0, related_anchor="last")
    _fill(buffer, feed, range(5))  # rows: 0, 5, 10, 0, 5 -> last episode (4) is on row y=5.5
    # anchor = final cell of episode 4 = (10, 5); N^1 holds only cells of row 5 -> episodes 1, 4
    assert buffer.anchor_cells.tolist() == [int(feed.discretiser(np.array([10.5, 5.5])))]
    np.testing.assert_array_equal(_sampled_episodes(buffer), [1, 4])
    assert buffer.last_related_episodes == 2


def test_anchor_episode_mode_and_mixing_with_uniform() -> None:
    feed = _feed()
    buffer = _buffer(feed, capacity_episodes=10, related_fraction=1.0, related_anchor="episode")
    _fill(buffer, feed, range(6))
    np.testing.assert_array_equal(_sampled_episodes(buffer), [2, 5])  # row 10 episodes
    buffer.related_fraction = 0.5
    np.testing.assert_array_equal(_sampled_episodes(buffer), np.arange(6))  # uniform half
    ids = np.concatenate([buffer.sample(256).observations["observation"][:, 0].numpy()
                          for _ in range(20)])
    share = np.isin(ids, [2, 5]).mean()  # 1/2 related + 1/2 * 2/6 uniform = 2/3
    assert share == pytest.approx(0.5 + 0.5 * 2 / 6, abs=0.04)


def test_index_forgets_episodes_overwritten_by_the_circular_buffer() -> None:
    feed = _feed()
    buffer = _buffer(feed, capacity_episodes=3, related_fraction=1.0, related_anchor="last")
    _fill(buffer, feed, range(3))
    assert sorted(buffer.episode_index.episode_ids().tolist()) == [0, 1, 2]
    _fill(buffer, feed, range(3, 4))  # episode 3 (row 0) overwrites episode 0 (row 0)
    assert sorted(buffer.episode_index.episode_ids().tolist()) == [1, 2, 3]
    assert 0 not in buffer.episode_span
    # the anchor row 0 was touched by episodes 0 and 3; 0 is gone from buffer and index
    np.testing.assert_array_equal(_sampled_episodes(buffer), [3])
    _fill(buffer, feed, range(4, 9))
    assert sorted(buffer.episode_index.episode_ids().tolist()) == [6, 7, 8]
    np.testing.assert_array_equal(_sampled_episodes(buffer), [8])  # row 10: 2, 5 forgotten


def test_her_relabelling_is_unchanged() -> None:
    feed = _feed()
    buffer = _buffer(feed, capacity_episodes=10, related_fraction=1.0, related_anchor="last")
    _fill(buffer, feed, range(4))
    batch = buffer.sample(512)
    ag = batch.next_observations["achieved_goal"].numpy()
    goals = batch.observations["desired_goal"].numpy()
    expected = make_env("PointMaze-U").unwrapped.compute_reward(ag, goals, None)
    np.testing.assert_array_equal(batch.rewards.numpy().ravel(), expected)
    relabelled = ~np.all(goals == [14.5, 14.5], axis=1)
    assert relabelled.mean() == pytest.approx(0.8, abs=0.01)  # her_ratio, as plain HER


def test_fraction_zero_is_plain_her_sampling() -> None:
    feed = _feed()
    buffer = _buffer(feed, capacity_episodes=10, related_fraction=0.0)
    _fill(buffer, feed, range(5))
    np.testing.assert_array_equal(_sampled_episodes(buffer), np.arange(5))


def test_the_buffer_keeps_the_raw_goals_of_its_last_update_phase() -> None:
    """``phase_goals``: every batch's desired goals since the last ``add()``, as the critic
    sees them before normalisation. With strategy ``final`` each is known by hand from the
    sampled transition's episode ``k`` (observation = (k, t)): a real transition keeps its
    stored goal (14.5, 14.5), a relabelled one gets the episode's final achieved goal
    (10.5, y_k); of 10, int(0.8 * 10) = 8 are relabelled, the 2 real ones come first."""
    from gsrl.sb3.normalize import GoalVecNormalize

    feed = _feed()
    buffer = _buffer(feed, capacity_episodes=10, related_fraction=0.5,
                     goal_selection_strategy="final")
    _fill(buffer, feed, range(3))
    norm = GoalVecNormalize(DummyVecEnv([lambda: make_env("PointMaze-U")]))
    norm.obs_rms["achieved_goal"].mean[:] = 7.5   # shared with desired_goal
    norm.obs_rms["achieved_goal"].var[:] = 4.0
    assert buffer.phase_goals().shape == (0, 2)

    def by_hand(batch) -> np.ndarray:
        episode = np.rint(batch.observations["observation"][:, 0].numpy()).astype(int)
        final = np.stack([np.full(10, 10.5), (episode % 3) * 5 + 0.5], axis=1)
        return np.concatenate([np.full((2, 2), 14.5), final[2:]]).astype(np.float32)

    np.random.seed(3)  # noqa: NPY002
    first = buffer.sample(10)                 # raw (no normaliser)
    second = buffer.sample(10, env=norm)      # normalised for the critic
    np.testing.assert_array_equal(first.observations["desired_goal"].numpy(), by_hand(first))
    np.testing.assert_array_equal(buffer.phase_goals(),
                                  np.concatenate([by_hand(first), by_hand(second)]))
    np.testing.assert_allclose(second.observations["desired_goal"].numpy(),
                               (by_hand(second) - 7.5) / 2.0, rtol=1e-4)
    # an add() ends the phase: its goals are kept until the next batch starts a new one
    _fill(buffer, feed, range(3, 4))
    assert len(buffer.phase_goals()) == 20
    third = buffer.sample(10)
    np.testing.assert_array_equal(buffer.phase_goals(), by_hand(third))


def test_the_route_to_a_goal_is_the_graphs_shortest_one_from_the_start() -> None:
    feed = _feed()
    assert feed.route_cells(np.array([3.5, 0.5])) is None      # no episode started
    _fill(feed=feed, buffer=_buffer(feed, capacity_episodes=10), episodes=range(1))
    phi = feed.discretiser
    feed.start_episode({"observation": np.zeros(2), "achieved_goal": np.array([0.5, 0.5])})
    route = feed.route_cells(np.array([3.2, 0.9]))                # row 0: 0.5, 1.5, 2.5, 3.5
    assert route == [int(phi(np.array([x, 0.5]))) for x in (0.5, 1.5, 2.5, 3.5)]
    assert feed.route_cells(np.array([3.5, 5.5])) is None       # never visited


def _fill_with_targets(buffer: RelatedHerReplayBuffer, feed: GraphFeed,
                       episodes: range) -> None:
    """As :func:`_fill`, each episode's info naming its own target (e + 0.5, y_e + 0.25) next to
    its own row y_e, which the stored desired goal (14.5, 14.5, the behaviour goal) hides."""
    for e in episodes:
        path = _path(e)
        target = np.array([e + 0.5, path[0, 1] + 0.25], np.float32)
        feed.start_episode({"observation": np.array([e, 0.0]), "achieved_goal": path[0]})
        for t in range(EP_LEN):
            nxt = _obs(e, t + 1, path[t + 1])
            feed.step(np.zeros(2), {"observation": nxt["observation"][0],
                                    "achieved_goal": path[t + 1]})
            buffer.add(_obs(e, t, path[t]), nxt, np.zeros((1, 2), np.float32),
                       np.array([-1.0]), np.array([t == EP_LEN - 1]), [{"target_goal": target}])


def test_target_relabel_replaces_hers_goals_by_the_episodes_own_target() -> None:
    """With ``target_relabel=1`` every relabelled goal is its episode's own target, read off the
    stored info, never the stored (behaviour) goal; its reward is recomputed for it: transition
    t of episode k ends at (t + 1.5, y_k), within the success radius 1 of (k + 0.5, y_k + 0.25)
    only for t = k - 1 (reward 0; -1 otherwise). The 2 real transitions of a batch of 10 keep
    their stored goal and reward."""
    feed = _feed()
    buffer = _buffer(feed, capacity_episodes=10, related_fraction=0.0, target_relabel=1.0)
    _fill_with_targets(buffer, feed, range(4))
    np.random.seed(0)  # noqa: NPY002
    rewarded = 0
    for _ in range(40):
        batch = buffer.sample(10)
        episode, t = np.rint(batch.observations["observation"].numpy()).astype(int).T
        goals = batch.observations["desired_goal"].numpy()
        np.testing.assert_array_equal(goals[:2], np.full((2, 2), 14.5, np.float32))
        np.testing.assert_array_equal(goals[2:], np.stack(
            [episode[2:] + 0.5, (episode[2:] % 3) * 5 + 0.75], axis=1).astype(np.float32))
        np.testing.assert_array_equal(batch.next_observations["desired_goal"].numpy(), goals)
        rewards = batch.rewards.numpy()[:, 0]
        np.testing.assert_array_equal(rewards[:2], [-1.0, -1.0])
        np.testing.assert_array_equal(rewards[2:], np.where(t[2:] == episode[2:] - 1, 0.0, -1.0))
        rewarded += int(np.sum(rewards[2:] == 0.0))
    assert rewarded > 0
    np.testing.assert_array_equal(buffer.phase_goals()[-8:], goals[2:])


def test_target_relabel_replaces_that_share_and_zero_changes_no_draw() -> None:
    """A share of 0.25 replaces ~25% of HER's goals; 0 keeps SB3's goals and random draws (the
    same seed samples the same batch as a buffer built without the key)."""
    feed = _feed()
    buffer = _buffer(feed, capacity_episodes=10, related_fraction=0.0, target_relabel=0.25)
    _fill_with_targets(buffer, feed, range(4))
    np.random.seed(1)  # noqa: NPY002
    goals = np.concatenate([buffer.sample(100).observations["desired_goal"].numpy()[20:]
                            for _ in range(20)])
    own = np.isclose(goals[:, 1] % 5, 0.75)
    assert np.mean(own) == pytest.approx(0.25, abs=0.03)

    batches = []
    for kwargs in ({}, {"target_relabel": 0.0}):
        feed = _feed()
        plain = _buffer(feed, capacity_episodes=10, related_fraction=0.0, **kwargs)
        _fill_with_targets(plain, feed, range(4))
        assert plain.target_goals is None
        np.random.seed(2)  # noqa: NPY002
        batches.append(plain.sample(50).observations["desired_goal"].numpy())
    np.testing.assert_array_equal(*batches)
    assert not np.any(np.isclose(batches[0][:, 1] % 5, 0.75))


def test_the_own_targets_survive_a_checkpoint() -> None:
    from gsrl.sb3.checkpoint import capture_buffer, restore_buffer

    feed = _feed()
    buffer = _buffer(feed, capacity_episodes=10, target_relabel=0.5)
    _fill_with_targets(buffer, feed, range(3))
    json_state, arrays, extra = capture_buffer(buffer)
    assert "target_goals" not in extra and arrays["buffer.target_goals"].shape == (30, 1, 2)
    fresh = _buffer(_feed(), capacity_episodes=10, target_relabel=0.5)
    restore_buffer(fresh, json_state, arrays)
    assert fresh.target_goals is not None and buffer.target_goals is not None
    np.testing.assert_array_equal(fresh.target_goals, buffer.target_goals)
    assert fresh.target_goals[25, 0].tolist() == [2.5, 10.75]


def test_a_bad_target_relabel_share_is_refused() -> None:
    with pytest.raises(ValueError, match="target_relabel"):
        _buffer(_feed(), capacity_episodes=10, target_relabel=1.5)
