"""The operating-point rules of the studies (mr_studies.common, sdof, quarter_car) on small arrays."""

import numpy as np
import pytest

from mr_studies import quarter_car, sdof
from mr_studies.common import Choice, edge_free_optimum, least_within, least_within_widened, on_edge

FALLING = np.array([5.0, 4.0, 3.0, 2.0, 1.0])  # an objective that keeps falling to the sweep's upper edge
RISING_WS = np.array([1.0, 1.1, 1.2, 1.3, 1.4])  # its working space, growing with the gain


def test_on_edge():
    assert on_edge(0, 5) and on_edge(4, 5) and not on_edge(2, 5)
    assert on_edge(0, 1)


def test_least_within():
    acc = np.array([3.0, 1.0, 2.0, 0.5])
    assert least_within(acc) == 3
    assert least_within(acc, [np.array([0.0, 0.0, 0.0, 9.0])], [1.0]) == 1
    assert least_within(acc, [np.array([0.0, 2.0, 0.0, 9.0]), np.array([5.0, 0.0, 0.0, 0.0])], [1.0, 1.0]) == 2
    assert least_within(acc, [np.full(4, 2.0)], [1.0]) is None
    # a non-finite objective never wins, a NaN constraint never meets its limit
    assert least_within(np.array([np.nan, 1.0, 2.0])) == 1
    assert least_within(np.array([1.0, 2.0]), [np.array([np.nan, 0.0])], [1.0]) == 1
    with pytest.raises(ValueError):
        least_within(acc, [acc], [])


def test_edge_free_optimum_keeps_an_interior_minimum():
    acc = np.array([3.0, 2.0, 1.0, 2.0, 3.0])
    assert edge_free_optimum(acc, np.full(5, 9.0), 1.0) == Choice(2, "minimum", False)


def test_edge_free_optimum_holds_the_constraint_when_the_minimum_is_on_the_edge():
    assert edge_free_optimum(FALLING, RISING_WS, 1.25) == Choice(2, "within_limits", False)
    assert edge_free_optimum(FALLING[::-1], RISING_WS[::-1], 1.25) == Choice(2, "within_limits", False)
    # the limit does not bind: the pick stays on the edge and says so
    assert edge_free_optimum(FALLING, RISING_WS, 10.0) == Choice(4, "within_limits", True)
    # nothing within the limit: the minimum on the edge, flagged
    assert edge_free_optimum(FALLING, RISING_WS, 0.5) == Choice(4, "minimum", True)
    with pytest.raises(ValueError):
        edge_free_optimum(np.full(3, np.nan), np.zeros(3), 1.0)


def test_least_within_widened():
    acc = np.array([1.0, 2.0, 3.0, 4.0])
    force = np.array([1.30, 1.08, 1.00, 0.90])
    travel = np.array([1.00, 1.04, 1.08, 0.95])
    # within the limits as given (tyre force within 5 %, travel held): only the last point, on the edge
    assert least_within_widened(acc, [force, travel], [1.0, 1.0], [0.05, 0.0], 0.05) == (
        Choice(3, "within_limits", True), (0.05, 0.0))
    # without it none qualifies; widened once (10 % / 5 %) the second point does
    choice, tols = least_within_widened(acc[:3], [force[:3], travel[:3]], [1.0, 1.0], [0.05, 0.0], 0.05)
    assert choice == Choice(1, "within_widened_limits", False) and tols == pytest.approx((0.10, 0.05))
    # an exact tie with the reference qualifies at zero tolerance
    assert least_within_widened(acc, [travel], [1.0], [0.0], 0.05)[0].index == 0
    with pytest.raises(ValueError, match="no point within"):
        least_within_widened(acc[:3], [force[:3]], [0.5], [0.0], 0.0)
    with pytest.raises(ValueError, match="finite"):
        least_within_widened(acc, [np.full(4, np.nan)], [1.0], [0.0], 0.05)
    with pytest.raises(ValueError, match="one reference"):
        least_within_widened(acc, [force, travel], [1.0], [0.0, 0.0], 0.05)


def test_quarter_car_rule_holds_the_working_space():
    reference = {"rms_tyre_force": 100.0, "rms_travel": 4.0}
    metrics = {"rms_body_acc": np.array([0.40, 0.42, 0.45, 0.50]),
               "rms_tyre_force": np.array([104.0, 104.0, 99.0, 99.0]),
               "rms_travel": np.array([4.1, 3.9, 3.8, 3.7])}
    choice, tols = quarter_car.choose_operating_point(metrics, reference)
    assert choice == Choice(1, "within_limits", False) and tols == quarter_car.TOLERANCES
    # the earlier rule (working space within 5 %) took the first, on the edge
    choice, _ = quarter_car.choose_operating_point(metrics, reference, quarter_car.EARLIER_TOLERANCES)
    assert choice == Choice(0, "within_limits", True)
    assert "RMS working space <= 1.00 x passive" in quarter_car.rule_text(*quarter_car.choose_operating_point(
        metrics, reference))


def test_sdof_rule_budgets_the_working_space_where_acceleration_keeps_falling():
    u = np.array([3.0, 2.0, 1.0, 2.0, 3.0])  # interior minimum at index 2, working space 1.0 there
    interior = {"rms_body_acc": u, "rms_travel": np.ones(5)}
    metrics = {sw.strategy: interior for sw in sdof.SWEEPS}
    metrics["fully_active_skyhook"] = {"rms_body_acc": FALLING, "rms_travel": np.array([1.2, 1.4, 1.5, 1.6, 1.7])}
    choices = sdof.choose_operating_points(metrics)
    assert all(c == Choice(2, "minimum", False) for s, c in choices.items() if s != "fully_active_skyhook")
    assert sdof.WS_BUDGET == pytest.approx(1.58)
    assert choices["fully_active_skyhook"] == Choice(2, "within_limits", False)  # 1.5 <= 1.58 < 1.6
