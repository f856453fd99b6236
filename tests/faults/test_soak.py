"""``mrs soak``: the realtime graph with the recorder and the JSON it reports.

The targets (zero drops, skipped < 0.1 %, ...) are figures of ``./mrs soak`` on a quiet machine
(docs/performance.md): the test checks that what is reported adds up, and prints it."""

from __future__ import annotations

import math

import pytest

from mrs_testing.graph_util import mrs_json, needs_install

pytestmark = [needs_install, pytest.mark.graph]


@pytest.mark.timeout(300)
def test_short_soak_reports(domain, tmp_path):
    r = mrs_json(["soak", "--minutes", "0.25", "--bag", str(tmp_path / "soak")], domain, timeout=240)
    print({k: r[k] for k in ("deadline_miss_rate", "late", "caught_up", "skipped", "start_lateness_ms",
                             "control_input_age_ms", "worst_input_age_ms", "dropped", "rss_growth_pct", "steps",
                             "cpu_per_step_us", "step_cpu_us")})
    assert {"deadline_miss_rate", "worst_input_age_ms", "dropped", "rss_growth_pct", "late", "caught_up",
            "skipped", "control_input_age_ms", "start_lateness_ms"} <= set(r)
    assert set(r["rss_growth_pct"]) == {"container"}  # composed: one process holds the graph and the recorder
    assert r["steps"] + r["skipped"] == r["steps_due"] == 15000  # 0.25 min at 1 kHz, exactly
    assert r["deadline_miss_rate"] == pytest.approx(r["skipped"] / r["steps_due"])
    assert set(r["step_cpu_us"]) == {"road", "plant", "damper", "controller"}
    assert all(math.isfinite(v) for v in r["rss_growth_pct"].values())
    assert r["dropped"] == sum(r["dropped_per_topic"].values())
    assert r["dropped"] < 0.05 * sum(r["recorded_per_topic"].values())  # the accounting is sane
    assert r["steps"] > 5000 and 0.0 <= r["deadline_miss_rate"] <= 1.0 and r["worst_input_age_ms"] > 0
