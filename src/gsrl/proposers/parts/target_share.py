"""``gsrl.target_share``: pursue the real target on a share of the episodes once it is on the
map (beyond the paper).

Once the real target's cell ``phi(g*)`` is a node of the graph (the agent has been there), each
episode pursues ``g*`` itself with probability ``share`` instead of the Eq. (4) goal. The goal
is still chosen and logged and the selector still learns from it; only the returned goal
differs, and the episode does not count as an outcome of the chosen cell (give-up, the reach
curriculum). Eq. (4) keeps choosing boundary goals after the target region is mapped, so the
policy would practise the evaluated task only through hindsight relabelling; OMEGA (Pitis et
al. 2020) switches from exploration goals to the desired goal the same way.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from gsrl.proposers.parts.base import Choice, Part

if TYPE_CHECKING:
    from gsrl.config import TrainConfig

__all__ = ["TargetShare"]


class TargetShare(Part):
    """Another goal than Eq. (4)'s on a share of the episodes (module docstring).

    Logs ``goal/target_known`` and ``goal/target_pursued``. State: its generator.

    :param share: probability of pursuing ``g*`` once its cell is known, in ``[0, 1]``
    :param seed: seed of the draws
    """

    key = "gsrl.target_share"

    def __init__(self, share: float, seed: int | None = None):
        if not 0.0 <= share <= 1.0:
            raise ValueError(f"target_share must be in [0, 1], got {share}")
        self.share = float(share)
        self.rng = np.random.default_rng(seed)

    @classmethod
    def from_config(cls, config: TrainConfig) -> TargetShare | None:
        share = config.gsrl.target_share
        return cls(share, seed=config.seed + 6) if share > 0 else None

    def chosen(self, choice: Choice) -> np.ndarray | None:
        known = int(choice.phi(choice.target)) in choice.graph
        pursue = known and bool(self.rng.random() < self.share)   # drawn once it is known
        choice.stats.update({"goal/target_known": float(known),
                             "goal/target_pursued": float(pursue)})
        return choice.target.copy() if pursue else None

    def get_state(self) -> dict[str, Any]:
        return {"rng": self.rng}

    def set_state(self, state: dict[str, Any]) -> None:
        self.rng = state["rng"]
