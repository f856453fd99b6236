"""Realtime runs locked to the wall clock: a deliberately slow step (the ``test.slow_step_s`` hook) is caught up,
or beyond ``realtime.max_catchup`` skipped with the road jumping along, and the schedule never drifts.  Judged
by the nodes' own counts (run + skipped = due), not by wall-clock assertions."""

from __future__ import annotations

import pytest
import yaml

from mr_bringup.scenario import resolve_path
from mrs_testing.graph_util import mrs_json, needs_install

pytestmark = [needs_install, pytest.mark.graph]
DURATION_S = 5.0
STEPS = 5000


def slow_plant_scenario(tmp_path, slow_s: float, every: int):
    doc = yaml.safe_load(resolve_path("quarter_car_onoff").read_text())
    doc["graph"]["mode"] = "realtime"
    doc["plant"]["ros__parameters"].update({"test.slow_step_s": slow_s, "test.slow_every": every})
    path = tmp_path / "slow_plant.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.mark.timeout(240)
@pytest.mark.parametrize("slow_s, every, skips", [(0.003, 250, False), (0.02, 1000, True)],
                         ids=["caught-up", "skipped"])
def test_slow_step_caught_up_without_drift(domain, tmp_path, slow_s, every, skips):
    r = mrs_json(["run", str(slow_plant_scenario(tmp_path, slow_s, every)), "--duration", str(DURATION_S),
                  "--bag", str(tmp_path / "bag"), "--no-plots"], domain, timeout=200)
    plant, road = r["nodes"]["plant"], r["nodes"]["road"]
    print({k: plant[k] for k in ("steps_due", "steps_run", "late", "caught_up", "skipped", "start_lateness_ms")})
    backlog = round(slow_s / 1e-3)
    slow = [k for k in range(STEPS) if (k + 1) % every == 0]  # the steps the hook slows down
    slow_steps = len(slow)
    # the last slow step is the run's last step: nothing comes due after it, so only the others leave a backlog
    followed = sum(k + backlog < STEPS for k in slow)
    for node in (plant, road):  # every step of the schedule was run or skipped, and the schedule ended on time
        assert node["steps_run"] + node["skipped"] == node["steps_due"] == STEPS
        assert node["steps"] == STEPS  # the step index: run and skipped alike (the road's record jumped along)
    assert plant["late"] >= slow_steps  # each slow step overran its deadline
    assert plant["caught_up"] >= followed  # and the steps its tick delayed ran back to back
    if skips:  # 20 steps behind with max_catchup 5: at least 14 skipped per slow step
        assert plant["skipped"] >= (backlog - 6) * followed
    # (a busy machine adds skips of its own: no upper bound is asserted)
    assert r["schedule"]["deadline_miss_rate"] == pytest.approx(plant["skipped"] / STEPS)
