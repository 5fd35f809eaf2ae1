"""The shape of a part: one mechanism of GSRL beyond the paper, its hooks and its state.

mrl builds an agent from a list of modules, each with its own hooks and state; a part is such
a module for GSRL. The paper's algorithm (Alg. 1) is :class:`~gsrl.proposers.gsrl.GSRLProposer`
alone; each mechanism beyond it is one :class:`Part` that overrides only the hooks it needs:

- :meth:`Part.certainty`: the graph's certainty estimator (instead of Def. 1);
- the goal choice, called by ``GSRLProposer.choose`` in this order with one :class:`Choice`:
  :meth:`Part.score` (a score term added to Eq. (4)'s value), :meth:`Part.verdict` (a
  candidate filter, ranked before the score: :mod:`gsrl.core.ranking`), :meth:`Part.chosen`
  (once the candidate is chosen: log it, or pursue another goal this episode);
- :meth:`Part.episode_end`: learn from whether the episode's behaviour goal was reached;
- the envs: :meth:`Part.wrap_train` (a wrapper of the training env), :meth:`Part.attach`
  (the SB3 model, once built), :meth:`Part.wrap_eval` (test-time planning on the
  evaluation env);
- checkpoints: :meth:`Part.get_state` / :meth:`Part.set_state`, the part's own state
  (:mod:`gsrl.state` saves exactly that and restores it into the rebuilt part).

:meth:`Part.from_config` builds the part from its configuration key, or returns ``None`` when
the key is off. The list of parts is :data:`gsrl.proposers.parts.PARTS`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from gsrl.core.ranking import Verdict

if TYPE_CHECKING:
    import gymnasium as gym
    from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

    from gsrl.config import TrainConfig
    from gsrl.core.certainty import GoodTuringCertainty
    from gsrl.core.discretiser import UniformDiscretiser
    from gsrl.core.graph import TransitionGraph
    from gsrl.proposers.graph_feed import GraphFeed
    from gsrl.sb3.wrappers import BehaviourGoalWrapper

__all__ = ["Choice", "Part", "add_random_prob"]


@dataclass
class Choice:
    """One goal choice (Alg. 1 lines 3-4) as the parts see it: the candidates, their values,
    the chosen group. Arrays are aligned with ``nodes``; built by ``GSRLProposer.choose``.

    :param graph: ``G^e_0``
    :param phi: the discretiser (goal -> cell)
    :param nodes: every candidate (the sorted union of the groups)
    :param values: ``V(s, g*)`` of each candidate (Eq. 4)
    :param group: the chosen group's cells, ``s_last`` last (Eq. 3)
    :param s_last: the previous episode's final cell
    :param start: the episode's start cell ``s_0``
    :param target: the env's real target ``g*``
    :param stats: the episode's ``goal/`` figures (parts add theirs)
    """

    graph: TransitionGraph
    phi: UniformDiscretiser
    nodes: np.ndarray
    values: np.ndarray
    group: np.ndarray
    s_last: int
    start: int
    target: np.ndarray
    stats: dict[str, float] = field(default_factory=dict)
    cell: int | None = None
    """the chosen candidate's cell, once chosen (line 4)"""

    @cached_property
    def hops_from_start(self) -> dict[int, int]:
        """BFS hops from ``s_0`` along recorded transitions (one BFS per choice, shared)."""
        return self.graph.bfs_hops(self.start)

    def start_hops(self, missing: float) -> np.ndarray:
        """``hops(s_0 -> node)`` of every candidate, ``missing`` where no path is recorded."""
        hops = self.hops_from_start
        return np.fromiter((hops.get(c, missing) for c in self.nodes.tolist()),
                           dtype=np.float64, count=self.nodes.size)

    def value_of(self, cell: int) -> float:
        """``V(s, g*)`` of the candidate ``cell``."""
        return float(self.values[np.searchsorted(self.nodes, cell)])


class Part:
    """One mechanism beyond the paper (module docstring). Every hook is a no-op here."""

    key: ClassVar[str] = ""
    """its configuration key (``gsrl.depth``), for messages"""
    plans_at_test_time: ClassVar[bool] = False
    """:meth:`wrap_eval` plans on the run's graph (an evaluation needs the graph)"""

    @classmethod
    def from_config(cls, config: TrainConfig) -> Part | None:
        """The part as ``config`` sets it up; ``None`` when its key is off."""
        raise NotImplementedError

    # ------------------------------------------------------------------ the graph
    def certainty(self) -> GoodTuringCertainty | None:
        """The graph's certainty estimator (``None``: this part has none)."""
        return None

    # ------------------------------------------------------------------ the goal choice
    def score(self, choice: Choice, scores: np.ndarray) -> np.ndarray:
        """A score term: the candidates' scores (Eq. 4's values plus earlier terms) with this
        part's term added, aligned with ``choice.nodes``."""
        return scores

    def verdict(self, choice: Choice) -> Verdict | None:
        """A candidate filter: which of ``choice.nodes`` it keeps (``None``: no verdict)."""
        return None

    def chosen(self, choice: Choice) -> np.ndarray | None:
        """Called once ``choice.cell`` is chosen; a goal to pursue this episode instead of the
        chosen cell's (``None``: the chosen cell's)."""
        return None

    def episode_end(self, reached: bool, goal_cell: int | None) -> None:
        """The episode ended.

        :param reached: its behaviour goal was reached at some step
        :param goal_cell: the chosen candidate it pursued; ``None`` when it pursued another
            goal (:meth:`chosen`)
        """

    # ------------------------------------------------------------------ the envs
    def wrap_train(self, env: gym.Env, behaviour: BehaviourGoalWrapper) -> gym.Env:
        """Wrap the training env (``env``: the stack so far, ``behaviour`` inside it)."""
        return env

    def attach(self, model: OffPolicyAlgorithm) -> None:
        """The SB3 model, once built around the training env."""

    def wrap_eval(self, env: gym.Env, feed: GraphFeed) -> gym.Env:
        """Wrap an evaluation env (test-time planning on ``feed``'s graph)."""
        return env

    # ------------------------------------------------------------------ checkpoints
    def get_state(self) -> dict[str, Any]:
        """The part's state, for checkpoints: plain values, numpy arrays and gsrl objects."""
        return {}

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore :meth:`get_state`'s output (restored into this part's current objects)."""


def add_random_prob(model: OffPolicyAlgorithm, prob: Callable[[], float]) -> None:
    """Add ``prob()`` to the model's extra random-action probability (its ``extra_random_prob``
    hook, :mod:`gsrl.sb3.agents`), after whatever a part attached before: the sum, capped at 1.
    """
    before = getattr(model, "extra_random_prob", None)
    if before is None:
        model.extra_random_prob = prob  # type: ignore[attr-defined]
    else:
        model.extra_random_prob = lambda: min(1.0, before() + prob())  # type: ignore[attr-defined]
