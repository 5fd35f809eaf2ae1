"""route_value_report: the critic's value of the target along the map's route, by hand."""

from __future__ import annotations

import numpy as np
import pytest

from gsrl.core.route_values import route_value_report


def test_values_rising_to_the_target_by_hand() -> None:
    gamma = 0.9
    d = np.arange(4, -1, -1)                      # 4, 3, 2, 1, 0 steps from the target
    values = -(1 - gamma ** d) / (1 - gamma)      # a critic that learnt one step per hop
    r = route_value_report(values, gamma)
    assert r["route/hops"] == 4.0 and r["route/value_rise"] == 1.0
    assert r["route/value_start"] == pytest.approx(-(1 - 0.9 ** 4) / 0.1)
    assert r["route/value_bound"] == pytest.approx(r["route/value_start"])   # one step a hop


def test_a_flat_or_falling_critic_and_the_edges() -> None:
    r = route_value_report(np.array([-10.0, -10.0, -11.0]), 0.5)
    assert r["route/value_rise"] == 0.0 and r["route/value_bound"] == pytest.approx(-1.5)
    one = route_value_report(np.array([-0.2]), 0.98)       # start in the target's cell
    assert one["route/hops"] == 0.0 and one["route/value_bound"] == 0.0
    assert one["route/value_rise"] == 1.0
    for bad in (np.array([]), np.array([-1.0, np.nan])):
        with pytest.raises(ValueError, match="finite values"):
            route_value_report(bad, 0.98)
