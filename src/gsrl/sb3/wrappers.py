"""Env wrapper that plays each training episode with a proposer's behaviour goal.

Alg. 1 lines 5-10: at ``reset()`` the goal proposer chooses the episode's behaviour goal
``g_e``; every observation's ``desired_goal`` is replaced by it and the reward and
``is_success`` are recomputed for it with the env's own ``compute_reward``. The real target's
success is kept in ``info["target_success"]`` for logging, and the target itself in every
step's ``info["target_goal"]`` (for ``target_relabel``). Evaluation envs are never wrapped,
so evaluation always sees the real target.

Gymnasium-Robotics envs work too: their mazes report ``info["success"]`` rather than
``is_success`` (read as the target's success), and an env that *terminates* when its own target
is reached (the mazes with ``continuing_task=False``) has its ``compute_terminated`` re-asked
for the behaviour goal, so reaching the real target does not end a behaviour-goal episode and
reaching the behaviour goal ends it as the env would for its own goal.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np

from gsrl.proposers.base import GoalProposer
from gsrl.proposers.graph_feed import GraphFeed


def success_function(env: gym.Env) -> Callable[[np.ndarray, np.ndarray], Any]:
    """How ``env`` judges success of an achieved goal for any goal.

    ``compute_success`` (gsrl envs, or a wrapper such as
    :class:`~gsrl.envs.robotics.generic.GoalEnvAdapter` that adds it to a library env) or the
    env's ``_is_success`` (Gymnasium-Robotics Fetch and hands); otherwise the sparse-reward
    convention ``reward == max reward`` is not knowable in general, so the env must provide one
    of the two.

    :param env: the goal env (wrappers are searched before the unwrapped env)
    :raises TypeError: the env has no way to judge success for another goal
    """
    try:
        fn = env.get_wrapper_attr("compute_success")
    except AttributeError:
        fn = getattr(env.unwrapped, "_is_success", None)
    if fn is None:
        raise TypeError(f"{type(env.unwrapped).__name__} has no compute_success() or "
                        "_is_success(): gsrl cannot judge success for a behaviour goal")
    return fn


def goal_success(env: gym.Env, achieved_goal: np.ndarray, goal: np.ndarray,
                 info: dict[str, Any]) -> float:
    """Success (0/1) of ``achieved_goal`` for ``goal`` as the env defines it
    (:func:`success_function`).

    :raises TypeError: the env has no way to judge success for another goal
    """
    return _scalar(success_function(env)(achieved_goal, goal))


def radius_success(radius: float) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """Success (``1.0``/``0.0``) within ``radius`` of the goal, ``||ag - g|| < radius``,
    vectorised over leading axes (the config key ``behaviour_radius``).

    :param radius: the radius (> 0)
    :raises ValueError: ``radius <= 0``
    """
    if not radius > 0:
        raise ValueError(f"radius must be > 0, got {radius}")

    def success(achieved_goal: np.ndarray, goal: np.ndarray) -> np.ndarray:
        gap = np.asarray(achieved_goal, dtype=np.float64) - np.asarray(goal, dtype=np.float64)
        return (np.linalg.norm(gap, axis=-1) < radius).astype(np.float64)

    return success


def _scalar(value: Any) -> float:
    """A success value (bool, numpy scalar or 1-element array) as a float."""
    return float(np.asarray(value).reshape(-1)[0])


class BehaviourGoalWrapper(gym.Wrapper):
    """Replace the desired goal by the proposer's behaviour goal for a whole episode.

    For the wrappers around it (e.g. :class:`WaypointWrapper`): :attr:`pursues_target` says
    whether this episode's behaviour goal is the real target, and :meth:`add_report` adds
    their own figures to each episode's goal report (``info["goal_report"]`` at the episode's
    end, logged per episode).

    :param env: a goal-conditioned env (dict observation with ``desired_goal``)
    :param proposer: chooses the behaviour goal at each reset
    :param feed: optional graph feed, given every transition before the proposer chooses
        (GSRL's map; HER runs keep a passive one for exploration statistics)
    :param success: how a behaviour goal other than the target is judged reached, ``(ag, g)
        -> 0/1`` (e.g. :func:`radius_success`); ``None``: the env's (:func:`success_function`)
    """

    def __init__(self, env: gym.Env, proposer: GoalProposer, feed: GraphFeed | None = None,
                 success: Callable[[np.ndarray, np.ndarray], Any] | None = None):
        super().__init__(env)
        self.proposer = proposer
        self.feed = feed
        self.behaviour_goal: np.ndarray | None = None
        self.target_goal: np.ndarray | None = None
        self._same_goal = True
        self._steps = 0                        # steps of the current episode
        self._reached_at: int | None = None    # first step the behaviour goal was reached
        self._goal_report: dict[str, float] = {}
        self._reporters: list[Callable[[], dict[str, float]]] = []
        # given, or looked up on the first behaviour-goal step (HER never needs it)
        self._success: Callable[[np.ndarray, np.ndarray], Any] | None = success
        terminated = getattr(env.unwrapped, "compute_terminated", None)
        self._compute_terminated = terminated if callable(terminated) else None

    @property
    def pursues_target(self) -> bool:
        """Whether this episode's behaviour goal is the env's real target itself (set at
        ``reset()``: the proposer returned the target, e.g. HER's, or GSRL's
        ``gsrl.target_share`` episodes)."""
        return self._same_goal

    def add_report(self, report: Callable[[], dict[str, float]]) -> None:
        """Add figures to every episode's goal report: ``report()`` is asked when an episode
        ends, and its entries join ``info["goal_report"]`` of that episode's last step.

        A wrapper around this one counts the episode's steps before passing each one in, so
        its figures include the last step.
        """
        self._reporters.append(report)

    def reset(self, **kwargs: Any) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        if self.feed is not None:
            self.feed.start_episode(obs)
        self.target_goal = np.array(obs["desired_goal"], copy=True)
        self.behaviour_goal = self.proposer.propose(obs)
        self._same_goal = bool(np.array_equal(self.behaviour_goal, self.target_goal))
        self._steps, self._reached_at, self._target_reached_at = 0, None, None
        self._goal_report = {} if self.feed is None else self.feed.goal_report(
            self.behaviour_goal, self.target_goal)
        return self._with_behaviour_goal(obs), info

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        if self.feed is not None:
            self.feed.step(action, obs)
        info = dict(info)
        info["target_goal"] = self.target_goal   # the episode's own target (the replay's)
        info["target_success"] = float(info.get("is_success", info.get("success", 0.0)))
        if self._target_reached_at is None and info["target_success"] > 0:
            self._target_reached_at = self._steps + 1
        if not self._same_goal:
            assert self.behaviour_goal is not None
            achieved = obs["achieved_goal"]
            # r_t = compute_reward(ag_{t+1}, g_e): the reward the agent gets for g_e (Alg. 1 l.10)
            reward = float(self.env.unwrapped.compute_reward(  # type: ignore[attr-defined]
                achieved, self.behaviour_goal, info))
            if self._success is None:
                self._success = success_function(self.env)
            info["is_success"] = _scalar(self._success(achieved, self.behaviour_goal))
            if self._compute_terminated is not None:  # GoalEnv API: a function of the goal
                terminated = bool(self._compute_terminated(achieved, self.behaviour_goal, info))
        self._steps += 1
        if self._reached_at is None and float(info.get("is_success", 0.0)) > 0:
            self._reached_at = self._steps
        if terminated or truncated:
            info["behaviour_goal"] = self.behaviour_goal
            info["pursued_target"] = self._same_goal
            # first step (1-based) at which the behaviour goal was reached; -1: never
            info["behaviour_goal_reached_at"] = -1 if self._reached_at is None \
                else self._reached_at
            # the same for the real target (success at any step, not only the last)
            info["target_reached_at"] = -1 if self._target_reached_at is None \
                else self._target_reached_at
            report = dict(self._goal_report)
            for more in self._reporters:
                report.update(more())
            info["goal_report"] = report
            self.proposer.episode_end(info)
        return self._with_behaviour_goal(obs), float(reward), terminated, truncated, info

    def _with_behaviour_goal(self, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        out = dict(obs)
        assert self.behaviour_goal is not None
        out["desired_goal"] = self.behaviour_goal.copy()
        return out


class EpisodeEndHook(gym.Wrapper):
    """Call a one-shot function when the current episode ends, *before* the VecEnv resets.

    The outermost gsrl wrapper of a training env. SB3's ``DummyVecEnv`` resets an env inside the
    ``step`` that ends its episode, and the reset already asks the goal proposer for the next
    behaviour goal; a checkpoint of the proposer, graph and env random state taken here is the
    state *between* two episodes, from which a resumed run replays that reset exactly.
    """

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self.callback: Callable[[], None] | None = None

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        out = self.env.step(action)
        if (out[2] or out[3]) and self.callback is not None:
            callback, self.callback = self.callback, None
            callback()
        return out


class WaypointWrapper(gym.Wrapper):
    """Beyond the paper (``gsrl.waypoint_hops``): the behaviour goal reached along the graph.

    Wraps :class:`BehaviourGoalWrapper`. While the behaviour goal's cell is more than ``hops``
    graph hops ahead, the policy sees a waypoint instead, the representative achieved goal of
    the cell :class:`~gsrl.core.waypoints.GraphRoute` names down the graph's hop distance, and
    the reward is recomputed for it (so a stored transition's reward matches the goal in its
    observation, as MAP's training planner does). ``info["is_success"]`` stays that of the
    behaviour goal, so go-explore, the reach curriculum and the logs judge the behaviour goal;
    ``goal/waypoint_steps`` counts the steps spent on waypoints (added to the episode's goal
    report through :meth:`BehaviourGoalWrapper.add_report`).

    With ``relabel_reward=False`` (``gsrl.eval_waypoints``: test-time planning on the graph,
    as MAP plans at test time) it wraps an evaluation env: the policy sees the waypoints
    towards the real target, while reward and success stay the env's own.

    With ``to_target=False`` (``gsrl.waypoints_to_target``) an episode whose behaviour goal is
    the real target itself (``gsrl.target_share``; :attr:`BehaviourGoalWrapper.pursues_target`)
    gets no waypoints: the policy acts for the far goal, so its actor and critic are trained on
    far goals as well as on waypoints.

    With ``store_target=True`` (``gsrl.target_route``) such an episode does get waypoints,
    and every step's info carries what the replay buffer stores instead of what the policy
    saw: ``info["stored_goal"]``, the real target, and ``info["stored_reward"]``, the reward for
    it (:class:`~gsrl.sb3.her_buffer.GoalHerReplayBuffer` reads them). The agent goes along
    the graph; the replay holds the route labelled with the target the evaluation asks for.

    With ``patience`` > 0 a waypoint the agent has not reached after that many steps ends
    the route for the rest of the episode: from then on the policy sees the goal itself
    (``gsrl.eval_waypoint_patience``; test-time planning must not hold back a policy that
    already knows the way when a waypoint is one it cannot reach).

    With ``clearance`` > 0 (``gsrl.route_clearance``) the route is the cheapest way on the map
    rather than the fewest hops, a cell costing ``1 + clearance x`` the share of its grid
    neighbours (within ``radius`` cells) not on the map
    (:func:`~gsrl.core.waypoints.clearance_costs`): it keeps off the cells along walls.

    With ``reach`` > 0 (``gsrl.waypoint_reach``) the waypoints are fixed when the episode
    starts: the first is chosen as above, and each is passed only once the achieved goal comes
    within ``reach`` of it (goal units), the next then ``hops`` further along the route from
    the passed one (:meth:`~gsrl.core.waypoints.GraphRoute.advance`), as a landmark planner
    hands out its landmarks (the hand waypoints that carry AntMaze-U's policy round the wall
    are fixed and passed within 1.0; docs/implementation_details.md).

    :param env: the behaviour-goal wrapper (training) or an evaluation env
    :param feed: the graph feed shared with the proposer (only read here)
    :param hops: how many hops ahead along the path the waypoint is
    :param relabel_reward: recompute the reward for the waypoint (training)
    :param to_target: also give waypoints when the behaviour goal is the real target
    :param patience: steps allowed per waypoint, 0 = no limit
    :param behaviour: the behaviour-goal wrapper inside ``env`` whose episodes it plans
        (training; needed with ``to_target=False`` or ``store_target=True``); ``None``: an
        evaluation env, whose goal is the target
    :param store_target: waypoints on the episodes that pursue the real target, their
        transitions stored for the target (above)
    :param clearance: the route's cost of a cell with no mapped neighbour, beyond its hop
        (0: the fewest hops)
    :param radius: the neighbours counted for the clearance: within this many cells
    :param reach: a waypoint is passed within this distance of it (goal units); 0: the graph
        rule
    """

    def __init__(self, env: gym.Env, feed: GraphFeed, hops: int, relabel_reward: bool = True,
                 to_target: bool = True, patience: int = 0,
                 behaviour: BehaviourGoalWrapper | None = None, store_target: bool = False,
                 clearance: float = 0.0, radius: int = 1, reach: float = 0.0):
        super().__init__(env)
        if clearance < 0 or radius < 1:
            raise ValueError(f"route clearance must be >= 0 and its radius >= 1 cell, got "
                             f"{clearance} and {radius}")
        if not reach >= 0:
            raise ValueError(f"waypoint reach must be >= 0, got {reach}")
        self.reach = float(reach)
        self.clearance = float(clearance)
        self.radius = int(radius)
        if (store_target or not to_target) and behaviour is None:
            raise ValueError("to_target=False and store_target=True need the behaviour-goal "
                             "wrapper (behaviour=...)")
        self.relabel_reward = relabel_reward
        self.to_target = to_target or store_target
        self.store_target = store_target
        self._storing = False                   # this episode stores the real target
        self.patience = int(patience)
        self.behaviour = behaviour
        if behaviour is not None:
            behaviour.add_report(self._report)
        self._on_aim = 0                        # steps since the waypoint last changed
        from gsrl.core.waypoints import GraphRoute

        self.feed = feed
        self.route = GraphRoute(feed.graph, hops)
        self._cell: int | None = None           # current waypoint cell (None: the goal)
        self._goal: np.ndarray | None = None    # its goal vector, fixed while it is the aim
        self._waypoint_steps = 0

    def reset(self, **kwargs: Any) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        goal_cell: int | None = int(self.feed.discretiser(obs["desired_goal"]))
        if not self.to_target and self.behaviour is not None and self.behaviour.pursues_target:
            goal_cell = None                    # act for the real target itself
        start = int(self.feed.discretiser(obs["achieved_goal"]))
        self._storing = self.store_target and self.behaviour is not None \
            and self.behaviour.pursues_target
        self._cell, self._goal, self._waypoint_steps, self._on_aim = None, None, 0, 0
        costs = None
        if self.clearance > 0 and goal_cell is not None:
            from gsrl.core.waypoints import clearance_costs

            costs = clearance_costs(self.feed.graph.nodes().tolist(),
                                    self.feed.discretiser.bins, self.clearance, self.radius)
        self.route.start(start, goal_cell, costs)
        self._aim(start)
        return self._with_waypoint(obs), info

    def _report(self) -> dict[str, float]:
        """This episode's figure for the goal report."""
        return {"goal/waypoint_steps": float(self._waypoint_steps)}

    def _aim(self, cell: int, achieved: np.ndarray | None = None) -> None:
        """Update the aim from the agent's cell, or with ``reach`` from its achieved goal
        (``None`` at the episode's start: the first waypoint, by the graph rule)."""
        if achieved is None:
            waypoint = self.route.waypoint(cell)
        elif self._goal is not None and np.linalg.norm(achieved - self._goal) <= self.reach:
            waypoint = self.route.advance()
        else:
            waypoint = self._cell
        if waypoint is not None and waypoint == self._cell and self.patience > 0:
            self._on_aim += 1
            if self._on_aim >= self.patience:   # not reached in time: the goal itself now
                self.route.start(cell, None)
                waypoint = None
        if waypoint != self._cell:
            self._cell, self._on_aim = waypoint, 0
            self._goal = None if waypoint is None else self.feed.graph.representative_goal(waypoint)

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        self._waypoint_steps += int(self._goal is not None)   # this action is for a waypoint
        obs, reward, terminated, truncated, info = self.env.step(action)
        if self._storing:   # the real target's goal and reward, for the replay buffer
            info["stored_goal"] = np.array(obs["desired_goal"], copy=True)
            info["stored_reward"] = float(reward)
        if self._goal is not None and self.relabel_reward:  # taken for the waypoint
            reward = float(self.env.unwrapped.compute_reward(  # type: ignore[attr-defined]
                obs["achieved_goal"], self._goal.astype(obs["desired_goal"].dtype), info))
        if not (terminated or truncated):
            achieved = np.asarray(obs["achieved_goal"], dtype=np.float64) if self.reach else None
            self._aim(int(self.feed.discretiser(obs["achieved_goal"])), achieved)
        return self._with_waypoint(obs), float(reward), terminated, truncated, info

    def _with_waypoint(self, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        if self._goal is None:
            return obs
        out = dict(obs)
        out["desired_goal"] = self._goal.astype(obs["desired_goal"].dtype)
        return out
