"""``gsrl.stuck_explore``: act at random once behaviour goals keep failing (beyond the paper).

Go-explore (:mod:`~gsrl.proposers.parts.go_explore`) adds random actions only after a goal is
reached, so an agent whose policy reaches nothing never changes what it does: it drives to the
same place every episode, the graph stops growing while free space next to it is unmapped, and
Eq. (4) keeps proposing goals on a boundary that no longer moves (the frozen maps of a large
maze with raw inputs, ``docs/implementation_details.md``).

This part counts ``n``, the training episodes in a row whose behaviour goal was reached at no
step. From ``n = k`` on, every action of the next episode is uniformly random with the extra
probability ``min(1, (n - k + 1) / k)``: ``1/k`` after ``k`` misses, fully random after
``2k - 1``. The first episode that reaches its behaviour goal ends it. The random steps are
stored like any other and relabelled by HER, so they feed the critic fresh transitions and the
graph fresh cells where the policy alone would add none.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from gsrl.proposers.parts.base import Choice, Part, add_random_prob

if TYPE_CHECKING:
    from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

    from gsrl.config import TrainConfig

__all__ = ["StuckExplore"]


class StuckExplore(Part):
    """The model's extra random actions after ``k`` missed episodes in a row (module docstring).

    Logs ``goal/stuck_random``, the episode's extra random-action probability. State: the
    count of missed episodes.

    :param k: missed episodes in a row from which random actions are added, ``>= 1``
    """

    key = "gsrl.stuck_explore"

    def __init__(self, k: int):
        if k < 1:
            raise ValueError(f"stuck_explore must be >= 1 to act randomly, got {k}")
        self.k = int(k)
        self.misses = 0   # training episodes in a row whose behaviour goal was never reached

    @classmethod
    def from_config(cls, config: TrainConfig) -> StuckExplore | None:
        return cls(config.gsrl.stuck_explore) if config.gsrl.stuck_explore > 0 else None

    def random_prob(self) -> float:
        """The extra random-action probability of every step of the current episode."""
        return min(1.0, max(0, self.misses - self.k + 1) / self.k)

    def chosen(self, choice: Choice) -> None:
        choice.stats["goal/stuck_random"] = self.random_prob()
        return None

    def episode_end(self, reached: bool, goal_cell: int | None) -> None:
        self.misses = 0 if reached else self.misses + 1

    def attach(self, model: OffPolicyAlgorithm) -> None:
        add_random_prob(model, self.random_prob)

    def get_state(self) -> dict[str, Any]:
        return {"misses": self.misses}

    def set_state(self, state: dict[str, Any]) -> None:
        self.misses = int(state["misses"])
