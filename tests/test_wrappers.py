"""BehaviourGoalWrapper invariants: the agent is rewarded for the behaviour goal exactly as the
env's compute_reward says; the real target's success is kept; evaluation envs are unwrapped."""

from __future__ import annotations

import numpy as np
import pytest

from gsrl.config import TrainConfig, build_config
from gsrl.envs.presets import make_env
from gsrl.proposers.base import EnvGoalProposer, GoalProposer
from gsrl.sb3.normalize import GoalVecNormalize, dummy_of
from gsrl.sb3.wrappers import BehaviourGoalWrapper, radius_success
from gsrl.train import build_agent, make_eval_env
from maze_walks import u_far_walked_feed


class FixedGoal(GoalProposer):
    def __init__(self, goal: np.ndarray) -> None:
        super().__init__()
        self.goal = goal
        self.ended: list[dict] = []

    def choose(self, observation):
        return self.goal

    def episode_end(self, info):
        self.ended.append(info)


def test_reward_is_compute_reward_for_the_behaviour_goal() -> None:
    goal = np.array([12.5, 2.5], dtype=np.float32)
    proposer = FixedGoal(goal)
    env = BehaviourGoalWrapper(make_env("PointMaze-U"), proposer)
    obs, _ = env.reset(seed=3)
    real_target = env.target_goal.copy()
    assert np.array_equal(obs["desired_goal"], goal)
    rng = np.random.default_rng(0)
    reached = 0
    for _ in range(200):
        # walk right along the bottom corridor so the behaviour goal is reached
        action = np.array([1.0, rng.uniform(-0.2, 0.2)], dtype=np.float32)
        obs, reward, terminated, truncated, info = env.step(action)
        assert np.array_equal(obs["desired_goal"], goal)
        expected = env.unwrapped.compute_reward(obs["achieved_goal"], goal, info)
        assert reward == float(expected)
        assert info["is_success"] == float(np.linalg.norm(obs["achieved_goal"] - goal) < 1.0)
        target_expected = float(np.linalg.norm(obs["achieved_goal"] - real_target) < 1.0)
        assert info["target_success"] == target_expected
        reached += info["is_success"] > 0
        if terminated or truncated:
            break
    assert reached > 0, "the walk never reached the behaviour goal"
    assert len(proposer.ended) == 1
    assert np.array_equal(proposer.ended[0]["behaviour_goal"], goal)


def test_her_proposer_leaves_the_env_untouched() -> None:
    plain = make_env("PointMaze-U")
    wrapped = BehaviourGoalWrapper(make_env("PointMaze-U"), EnvGoalProposer())
    o1, _ = plain.reset(seed=5)
    o2, _ = wrapped.reset(seed=5)
    for k in o1:
        assert np.array_equal(o1[k], o2[k])
    for _ in range(20):
        a = np.array([0.7, 0.3], dtype=np.float32)
        s1, s2 = plain.step(a), wrapped.step(a)
        assert s1[1] == s2[1]
        for k in s1[0]:
            assert np.array_equal(s1[0][k], s2[0][k])


def test_evaluation_env_sees_the_real_target_only() -> None:
    assert not isinstance(make_eval_env(TrainConfig(normalize=False)), GoalVecNormalize)
    config = TrainConfig(normalize=True)
    eval_env = make_eval_env(config)
    assert isinstance(eval_env, GoalVecNormalize) and not eval_env.training   # stats copied in
    envs = dummy_of(eval_env).envs
    assert not any(isinstance(e, BehaviourGoalWrapper) for e in _wrapper_chain(envs[0]))
    eval_env.reset()
    np.testing.assert_allclose(eval_env.get_original_obs()["desired_goal"][0], [2.5, 12.5])
    train_env = build_agent(config).env
    assert any(isinstance(e, BehaviourGoalWrapper)
               for e in _wrapper_chain(dummy_of(train_env).envs[0]))


def _wrapper_chain(env):
    chain = [env]
    while hasattr(env, "env"):
        env = env.env
        chain.append(env)
    return chain


@pytest.mark.parametrize("sets, train_len, eval_len", [
    ([], 200, 500),                                               # PointMaze-U's preset (F.2)
    (["train_episode_steps=50", "eval_episode_steps=60"], 50, 60),
])
def test_episode_length_keys_set_the_training_and_evaluation_episodes(
        sets: list[str], train_len: int, eval_len: int) -> None:
    config = build_config(None, [*sets, "buffer_size=1000", "env=PointMaze-U", "algo=her"])
    agent = build_agent(config)
    lengths = []
    for env in (agent.env, make_eval_env(config, agent)):
        env.reset()
        steps, done = 0, False
        while not done:
            _, _, dones, _ = env.step(np.array([env.action_space.sample()]))
            steps, done = steps + 1, bool(dones[0])
        lengths.append(steps)
    assert lengths == [train_len, eval_len]


def test_an_outer_wrapper_adds_to_the_goal_report_through_the_public_api() -> None:
    """The waypoint wrapper's goal/waypoint_steps joins the episode's goal report by
    BehaviourGoalWrapper.add_report; standing still with a far goal (the U's far end, next to
    the target), every step acts for the first waypoint."""
    from gsrl.sb3.wrappers import WaypointWrapper

    class Far(GoalProposer):
        def choose(self, observation):
            return np.array([3.5, 12.5], dtype=observation["desired_goal"].dtype)

    base = make_env("PointMaze-U-Far", max_episode_steps=12)
    feed = u_far_walked_feed(base.reset(seed=0)[0]["achieved_goal"].astype(np.float64))
    behaviour = BehaviourGoalWrapper(base, Far(), feed)
    env = WaypointWrapper(behaviour, feed, hops=4, behaviour=behaviour)
    env.reset(seed=0)
    assert env.route.aim is not None and not behaviour.pursues_target
    for _ in range(12):
        *_, info = env.step(np.zeros(2, np.float32))
    assert info["goal_report"]["goal/waypoint_steps"] == 12.0
    assert {"goal/is_s_last", "goal/on_boundary"} <= set(info["goal_report"])


def test_radius_success_by_hand() -> None:
    success = radius_success(0.5)
    assert success(np.array([0.0, 0.0]), np.array([0.3, 0.4])) == 0.0     # 0.5: not < 0.5
    assert success(np.array([0.0, 0.0]), np.array([0.3, 0.39])) == 1.0
    np.testing.assert_array_equal(
        success(np.array([[0.0, 0.0], [1.0, 1.0]]), np.array([[0.0, 0.1], [2.0, 1.0]])),
        [1.0, 0.0])
    with pytest.raises(ValueError, match="radius must be > 0"):
        radius_success(0.0)


def test_behaviour_radius_judges_behaviour_goals_but_not_the_target() -> None:
    """A behaviour goal 0.6 from the start is reached at once for the env (success radius 1.0)
    and never with behaviour_radius=0.1 while the point stands still; the target's success is
    the env's either way; the config key reaches the training env's wrapper."""
    for radius, expected in ((None, 1.0), (0.1, 0.0)):
        env = make_env("PointMaze-U")
        obs, _ = env.reset(seed=3)
        goal = (obs["achieved_goal"] + np.array([0.6, 0.0])).astype(np.float32)
        wrapped = BehaviourGoalWrapper(
            env, FixedGoal(goal), success=None if radius is None else radius_success(radius))
        wrapped.reset(seed=3)
        for _ in range(5):
            obs, _, _, _, info = wrapped.step(np.zeros(2, dtype=np.float32))
            assert info["is_success"] == expected
            target = env.unwrapped.compute_success(obs["achieved_goal"], wrapped.target_goal)
            assert info["target_success"] == float(target)
    agent = build_agent(build_config(sets=["env=PointMaze-U", "algo=gsrl", "behaviour_radius=0.1",
                                           "net_arch=[16,16]", "progress_bar=false"]))
    found = agent.model.get_env().envs[0]
    while not isinstance(found, BehaviourGoalWrapper):
        found = found.env
    assert found._success is not None
    assert found._success(np.zeros(2), np.array([0.05, 0.0])) == 1.0
    assert found._success(np.zeros(2), np.array([0.5, 0.0])) == 0.0
