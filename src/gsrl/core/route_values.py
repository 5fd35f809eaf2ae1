"""What the critic makes of the route the map already holds (a diagnostic, beyond the paper).

The graph knows a route from the start to the target's cell once the target's cell is mapped
(BFS, as the paper plans: App. B); whether the policy can follow it depends on whether the
critic's value of the target rises along it. Given ``V(s_i, g)`` for the route's cells
``s_0`` (start) .. ``s_n`` (the target's cell), in the -1-per-step convention
(``V = -(1 - gamma^d) / (1 - gamma)`` for a goal ``d`` steps away):

- ``route/hops``: ``n``, the graph distance from the start to the target;
- ``route/value_start``: ``V(s_0, g)``, the critic's value of the target at the start;
- ``route/value_bound``: ``-(1 - gamma^n) / (1 - gamma)``, the value the start would have if
  every hop took one env step: a hop crosses one cell, which on the built-in mazes takes at
  least one step (``max_step = 1`` cell), so the true value is at most this, and a critic far
  below it has not learnt the route;
- ``route/value_rise``: the share of the ``n`` hops along which the value rises (1.0: a
  policy greedy on the critic is pulled along the whole route; 0.5: the value is flat noise).

Numpy only; :class:`gsrl.sb3.callbacks.EpisodeStatsCallback` logs it per training episode.
"""

from __future__ import annotations

import numpy as np

__all__ = ["route_value_report"]


def route_value_report(values: np.ndarray, gamma: float) -> dict[str, float]:
    """The ``route/`` figures (module docstring) of the values along one route.

    :param values: ``V(s_i, g)`` for the route ``s_0 .. s_n`` (at least one value)
    :param gamma: the discount
    :raises ValueError: no value, or a non-finite one

    >>> r = route_value_report(np.array([-3.0, -2.5, -2.7, -0.5]), gamma=0.5)
    >>> r["route/hops"], r["route/value_start"], r["route/value_bound"]
    (3.0, -3.0, -1.75)
    >>> round(r["route/value_rise"], 3)
    0.667
    """
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    if v.size == 0 or not np.all(np.isfinite(v)):
        raise ValueError("route_value_report needs finite values along the route")
    hops = v.size - 1
    g = float(gamma)
    rise = float(np.mean(np.diff(v) > 0)) if hops else 1.0
    return {"route/hops": float(hops), "route/value_start": float(v[0]),
            "route/value_bound": -(1.0 - g ** hops) / (1.0 - g), "route/value_rise": rise}
