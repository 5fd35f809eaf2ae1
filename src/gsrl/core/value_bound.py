"""The map's upper bound on a goal's value (beyond the paper: the config key ``value_bound``).

Every edge of the transition graph is one observed env step, so the fewest steps the map
knows from a state ``s`` to a goal ``g`` is the number of hops ``h`` from ``s``'s cell to
``g``'s (BFS on the graph, as the paper plans: App. B). A goal ``k`` steps away is worth at
most what reaching it in ``k`` steps and staying there pays:

    V(s, g) <= (r_fail (1 - gamma^k) + r_success gamma^k) / (1 - gamma)

(``-(1 - gamma^k) / (1 - gamma)`` for -1/0 rewards). ``k = max(0, h - slack)``: ``slack`` hops
of leeway for where in its cell the state lies and for the success radius, so that a goal the
agent can reach in fewer steps than the map knows is not bounded too hard. A goal off the map,
or with no route on it, gets no bound (``+inf``): the map knows nothing of it (the return
range's bound is ``target_clip``'s).

Measured reason (PointMaze-U-Far, ``docs/results/maze_backbone``): when GSRL's policy alone
fails, its critic values the far target *above* this bound (``route/value_start`` over
``route/value_bound``) in most evaluations, i.e. it believes the target closer than any route
the map holds; when the policy alone succeeds, the critic is below it.

Numpy only; :class:`gsrl.sb3.map_bound.MapValueBound` feeds it the hops of a replay batch.
"""

from __future__ import annotations

import numpy as np

__all__ = ["value_upper_bound"]


def value_upper_bound(hops: np.ndarray, gamma: float, slack: int,
                      reward_levels: tuple[float, float] = (-1.0, 0.0)) -> np.ndarray:
    """The upper bound on ``V(s, g)`` of each pair ``h`` hops apart on the map (module docstring).

    :param hops: graph hops per pair, int; negative: off the map or no route (``+inf``)
    :param gamma: discount in (0, 1)
    :param slack: hops of leeway, ``>= 0``
    :param reward_levels: ``(failure reward, success reward)`` per step
    :raises ValueError: gamma outside (0, 1) or a negative slack

    >>> value_upper_bound(np.array([3, 1, 0, -1]), gamma=0.5, slack=1)
    array([-1.5,  0. ,  0. ,  inf])
    >>> value_upper_bound(np.array([3, -1]), gamma=0.5, slack=1, reward_levels=(0.0, 1.0))
    array([0.5, inf])
    """
    if not 0.0 < gamma < 1.0:
        raise ValueError(f"gamma={gamma}: must lie in (0, 1)")
    if slack < 0:
        raise ValueError(f"slack={slack}: must be >= 0")
    fail, success = (float(r) for r in reward_levels)
    h = np.asarray(hops, dtype=np.int64)
    k = np.maximum(h - int(slack), 0)
    reach = np.power(float(gamma), k)
    bound = (fail * (1.0 - reach) + success * reach) / (1.0 - float(gamma))
    return np.where(h < 0, np.inf, bound)
