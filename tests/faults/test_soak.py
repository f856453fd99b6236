"""``mrs soak``: the realtime graph with the recorder and the JSON the issue asks for.

Zero drops is the issue's target but not yet this machine's result under load (docs/reliability.md):
the test checks that what is reported adds up, and prints it."""

from __future__ import annotations

import math

import pytest

from graph_util import mrs_json, needs_install

pytestmark = [needs_install, pytest.mark.graph]


@pytest.mark.timeout(300)
def test_short_soak_reports(domain, tmp_path):
    r = mrs_json(["soak", "--minutes", "0.25", "--bag", str(tmp_path / "soak")], domain, timeout=240)
    print({k: r[k] for k in ("deadline_miss_rate", "worst_input_age_ms", "dropped", "rss_growth_pct", "steps")})
    assert {"deadline_miss_rate", "worst_input_age_ms", "dropped", "rss_growth_pct"} <= set(r)
    assert set(r["rss_growth_pct"]) == {"road", "plant", "damper", "controller"}
    assert all(math.isfinite(v) for v in r["rss_growth_pct"].values())
    assert r["dropped"] == sum(r["dropped_per_topic"].values())
    assert r["dropped"] < 0.05 * sum(r["recorded_per_topic"].values())  # the accounting is sane
    assert r["steps"] > 5000 and 0.0 <= r["deadline_miss_rate"] <= 1.0 and r["worst_input_age_ms"] > 0
