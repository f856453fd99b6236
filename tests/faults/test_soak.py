"""``mrs soak``: the realtime graph with the recorder; the JSON the issue asks for, and no message lost."""

from __future__ import annotations

import math

import pytest

from graph_util import mrs_json, needs_install

pytestmark = [needs_install, pytest.mark.graph]


@pytest.mark.timeout(300)
def test_short_soak_reports_and_drops_nothing(domain, tmp_path):
    r = mrs_json(["soak", "--minutes", "0.25", "--bag", str(tmp_path / "soak")], domain, timeout=240)
    print({k: r[k] for k in ("deadline_miss_rate", "worst_input_age_ms", "dropped", "rss_growth_pct", "steps")})
    assert {"deadline_miss_rate", "worst_input_age_ms", "dropped", "rss_growth_pct"} <= set(r)
    assert set(r["rss_growth_pct"]) == {"road", "plant", "damper", "controller"}
    assert all(math.isfinite(v) for v in r["rss_growth_pct"].values())
    assert r["dropped"] == 0, r["dropped_per_topic"]  # every published message is in the bag
    assert r["steps"] > 5000 and 0.0 <= r["deadline_miss_rate"] <= 1.0 and r["worst_input_age_ms"] > 0
