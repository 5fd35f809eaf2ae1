"""Ranking goal candidates: explicit filters first, then the score.

Eq. (4) ranks the chosen group's members by value alone. The filters beyond the paper
(``gsrl.last_candidate``, ``gsrl.give_up``, ``gsrl.reach``) each give a :class:`Verdict`: which
candidates it keeps, and optionally how the ones it drops rank among themselves. The order of
preference is lexicographic:

1. by each verdict in turn, highest priority first: kept before dropped;
2. then by score, highest first; a candidate dropped by a verdict that has an ``order`` of
   its own is ranked by that order instead of its score (the reach filter: when no candidate
   is reachable, the most reachable one, whatever its value);
3. ties in candidate order (boundary nodes before the appended ``s_last``).

A worked example (:func:`rank`): scores ``[5, 9, 7, 8]``, one verdict keeping
``[True, False, True, False]``: the kept candidates 0 and 2 come first, by score (7 > 5),
then the dropped 1 and 3 by score (9 > 8): ``[2, 0, 1, 3]``. With ``order = [0, -3, 0, -1]``
on that verdict the dropped ones rank by it instead (-1 > -3): ``[2, 0, 3, 1]``.

Numpy only; :func:`gsrl.core.groups.best_in_group` takes the first of this order.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["Verdict", "rank"]


@dataclass(frozen=True)
class Verdict:
    """One filter's verdict on a candidate set (arrays aligned with the candidates).

    :param keep: bool, the candidates the filter keeps (they rank above the others)
    :param order: how the candidates it drops rank among themselves, higher first, instead of
        their score; ``None``: by score like the kept ones
    """

    keep: np.ndarray
    order: np.ndarray | None = None

    def take(self, index: np.ndarray) -> Verdict:
        """The verdict on the candidates ``index`` (e.g. one group's members)."""
        return Verdict(self.keep[index], None if self.order is None else self.order[index])


def rank(scores: np.ndarray, verdicts: Sequence[Verdict] = ()) -> np.ndarray:
    """The candidates' order of preference (module docstring), best first.

    :param scores: float scores of the candidates; non-finite ones rank as ``-inf``
    :param verdicts: the filters' verdicts on the same candidates, highest priority first
    :returns: int64 indices into ``scores``
    """
    s = np.asarray(scores, dtype=np.float64)
    n = s.size
    last = np.where(np.isfinite(s), s, -np.inf)
    for v in reversed(verdicts):           # the highest-priority verdict's order applies last
        if v.keep.shape != (n,) or (v.order is not None and v.order.shape != (n,)):
            raise ValueError(f"a verdict of shape {v.keep.shape} on {n} candidates")
        if v.order is not None:
            last = np.where(v.keep, last, v.order)
    # np.lexsort sorts by its last key first, ascending: dropped (True) after kept, the
    # highest score first (by -score), ties by index
    keys = [np.arange(n), -last, *(~np.asarray(v.keep, dtype=bool) for v in reversed(verdicts))]
    return np.lexsort(keys)
