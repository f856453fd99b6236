"""``mrs study estimation``: its JSON, files and conclusions on short runs (issue 19)."""

from __future__ import annotations

import contextlib
import io
import json
import pathlib

import pytest

from mr_bringup import cli
from mr_studies import estimation as study_module
from mrs_testing.graph_util import needs_install

pytestmark = needs_install  # the study is found through its installed entry point, as `mrs study` finds it

DURATION = "15"
METRICS = {"rms_body_acc", "rms_tyre_force", "rms_travel", "cba_improvement_pct", "wcf_improvement_pct",
           "sws_improvement_pct"}


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """Through the command line, as a user runs it."""
    out = tmp_path_factory.mktemp("estimation")
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert cli.main(["study", "estimation", "--duration", DURATION, "--out", str(out), "--json"]) == 0
    return json.loads(buf.getvalue())


@pytest.mark.timeout(600)
def test_json_shape_files_and_report(study):
    assert set(study["strategies"]) == set(study_module.STRATEGIES)
    for row in study["strategies"].values():
        assert METRICS <= set(row["true"])
        assert set(row["estimated"]) == set(study_module.ESTIMATORS) == set(row["cba_loss_pts"])
        for e, m in row["estimated"].items():
            assert METRICS <= set(m)
            assert set(m["rms_error_pct"]) == set(study_module.SIGNALS)
            assert row["cba_loss_pts"][e] == pytest.approx(row["true"]["cba_improvement_pct"]
                                                           - m["cba_improvement_pct"])
    for row in study["estimators"].values():
        assert set(row["rms_error_pct"]) == set(study_module.SIGNALS)
        assert set(row["phase_lag_deg"]["body_velocity"]) == {"body_mode", "wheel_mode"}
    sweep = study["noise_sweep"]
    assert sweep["factors"] == list(study_module.NOISE_FACTORS)
    assert len(sweep["accel_noise_density"]) == len(sweep["factors"])
    names = {pathlib.Path(p).name for p in study["plots"]}
    assert names == {"estimation_improvements.png", "estimation_noise_sweep.png", "estimation_traces.png"}
    assert all(pathlib.Path(p).stat().st_size > 10_000 for p in study["plots"])
    report = pathlib.Path(study["report"]).read_text()
    assert "What estimating the states costs" in report and "| on/off skyhook | true |" in report
    saved = json.loads((pathlib.Path(study["report"]).parent / "estimation.json").read_text())
    assert saved["conclusions"] == study["conclusions"]


@pytest.mark.timeout(600)
@pytest.mark.parametrize("conclusion", ["kalman_better_than_filtered_integration", "kalman_costs_less_comfort",
                                        "mr_damper_strategies_lose_most_comfort", "comfort_falls_with_sensor_noise",
                                        "datasheet_noise_not_the_limit"])
def test_conclusions(study, conclusion):
    assert study["conclusions"][conclusion], (conclusion, study["strategies"], study["estimators"])


@pytest.mark.timeout(600)
def test_the_figures_behind_the_conclusions(study):
    """The passive car: the Kalman filter within 15 % RMS on every velocity, the filtered integration within 40 %;
    its damper velocity lags by about the 30 Hz differentiator's 22 deg at the wheel hop (docstring), the Kalman
    filter's by less than 10 deg."""
    kalman, filtered = study["estimators"]["kalman"], study["estimators"]["filtered_integration"]
    assert max(kalman["rms_error_pct"].values()) < 15.0
    assert max(filtered["rms_error_pct"].values()) < 40.0
    assert 15.0 < filtered["phase_lag_deg"]["damper_velocity"]["wheel_mode"] < 35.0
    assert abs(kalman["phase_lag_deg"]["damper_velocity"]["wheel_mode"]) < 10.0
    onoff = study["strategies"]["onoff_skyhook"]
    assert onoff["cba_loss_pts"]["kalman"] > 1.0  # estimation costs the on/off law comfort


def test_the_study_refuses_what_it_sets_itself(tmp_path, capsys):
    assert cli.main(["study", "estimation", "--duration", "3", "--out", str(tmp_path), "--set",
                     "sensors.accel_noise_density=1e-3"]) == 2
    err = capsys.readouterr().err
    assert "--set sensors.accel_noise_density=1e-3: the study sets this parameter itself" in err
    assert "estimator.model" in err
