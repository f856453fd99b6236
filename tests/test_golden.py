"""``mrs sim --json`` of every shipped scenario, on a short run, equals the recorded golden JSON
(tests/golden): moving code between packages changes no number."""

from __future__ import annotations

import json

import pytest

from mr_bringup import cli
from mr_bringup.scenario import scenario_names
from mrs_testing import golden_util

#: Past every suspension scenario's analysis skip (2 s), so RMS and peak are both measured; the drop test
#: only to the first stroke, the Ch. 4 strut tests into their first motion.
DURATION_S = {"landing_i23_mr": "0.15", "ch4_velocity_step": "0.1", "ch4_current_step": "0.12",
              "ch4_stationary": "0.5", "ch4_sine_25mm": "0.1", "ch4_sine_10mm": "0.1", "ch4_half_sine": "0.1"}
#: ``fl_rig`` and ``fl_rig_carrera`` drive the damper alone (``mrs tune-fl``); ``mrs sim`` has no metric for them.
NOT_ANALYSED = {"fl_rig", "fl_rig_carrera"}


@pytest.mark.timeout(300)
@pytest.mark.parametrize("name", sorted(set(scenario_names()) - NOT_ANALYSED))
def test_sim_json_equals_golden(name, tmp_path, capsys):
    capsys.readouterr()
    assert cli.main(["sim", name, "--json", "--no-plots", "--duration", DURATION_S.get(name, "4"),
                     "--bag", str(tmp_path / "bag")]) == 0
    golden_util.check(f"sim_{name}", json.loads(capsys.readouterr().out))
