"""Improvement over a reference: > 0 when lower (better) than the reference."""

import pytest

from mr_analysis.metrics import improvement_pct


def test_improvement():
    assert improvement_pct(0.9, 1.0) == pytest.approx(10.0)
    assert improvement_pct(1.1, 1.0) == pytest.approx(-10.0)
