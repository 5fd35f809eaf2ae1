"""``gsrl.target_share``: pursue the real target on a share of the episodes once it is on the
map (beyond the paper).

Once the real target's cell ``phi(g*)`` is a node of the graph (the agent has been there), each
episode pursues ``g*`` itself with probability ``share`` instead of the Eq. (4) goal. The goal
is still chosen and logged and the selector still learns from it; only the returned goal
differs, and the episode does not count as an outcome of the chosen cell (give-up, the reach
curriculum). Eq. (4) keeps choosing boundary goals after the target region is mapped, so the
policy would practise the evaluated task only through hindsight relabelling; OMEGA (Pitis et
al. 2020) switches from exploration goals to the desired goal the same way.

``gsrl.target_share_unmapped`` is the probability of pursuing ``g*`` *before* its cell is on
the map (0 by default: explore until ``g*`` is reached), as HER pursues it from the first
episode on.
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
    :param unmapped: probability of pursuing ``g*`` while its cell is not known, in ``[0, 1]``
    """

    key = "gsrl.target_share"

    def __init__(self, share: float, seed: int | None = None, unmapped: float = 0.0):
        for name, value in (("target_share", share), ("target_share_unmapped", unmapped)):
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {value}")
        self.share = float(share)
        self.unmapped = float(unmapped)
        self.rng = np.random.default_rng(seed)

    @classmethod
    def from_config(cls, config: TrainConfig) -> TargetShare | None:
        g = config.gsrl
        share, unmapped = g.target_share, g.target_share_unmapped or 0.0
        return cls(share, seed=config.seed + 6, unmapped=unmapped) \
            if share > 0 or unmapped > 0 else None

    def chosen(self, choice: Choice) -> np.ndarray | None:
        known = int(choice.phi(choice.target)) in choice.graph
        share = self.share if known else self.unmapped
        pursue = share > 0 and bool(self.rng.random() < share)   # no draw at a share of 0
        choice.stats.update({"goal/target_known": float(known),
                             "goal/target_pursued": float(pursue)})
        return choice.target.copy() if pursue else None

    def get_state(self) -> dict[str, Any]:
        return {"rng": self.rng}

    def set_state(self, state: dict[str, Any]) -> None:
        self.rng = state["rng"]
