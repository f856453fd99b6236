"""``mrs identify damper``: the MR damper model of Sec. 5.2 recovered from bags of the displacement rig.

The synthetic tests are 4 s of the ``fl_rig`` scenario (broadband 0-25 Hz displacement, linearised force
generator, Sec. 5.4) run on the offline engine through the project's scenario loading, with a damper whose
parameters differ from the block's defaults (:data:`TRUTH`); the identification starts from the defaults.

* noise-free, our bag (BagWriter): every fitted parameter within 1 % of the truth;
* with the DAMPER_RIG instruments of mr_analysis.instruments on force, displacement and velocity (16-bit
  load cell, displacement transducer, derived velocity), noise seed 0: every estimate within 3 standard
  errors, the recorded displacement and velocity low-passed at 50 Hz (without, the errors-in-variables bias
  is tens of standard errors, as the tool's docstring says);
* a bag as ``ros2 bag record -a`` writes it (tests/mrs_testing/ros2_record.py: MCAP of rosbag2_storage_mcap on
  Jazzy, metadata version 9 with ros_distro, QoS and type hashes, leading-slash topics, /rosout,
  /parameter_events and /events/write_split beside the data, wall-clock receive times with a latency of their
  own per topic and exponential jitter per message): within 1 %, aligned by message index;
* the same with lost messages: aligned in time instead, within 1 %;
* a bag without the topics it needs is refused with a message naming them.
"""

import json

import numpy as np
import pytest
import yaml

from mr_analysis import instruments
from mr_analysis.bags import BagWriter
from mr_analysis.signals import MissingTopicsError
from mr_bringup import cli
from mr_bringup.scenario import load_scenario, parse_scenario
from mr_damper_model.damper_identify_tool import DEFAULT_PARAMS, TOPICS, identify_damper
from mr_damper_model.dynamic_damper import MRDamper
from mr_sim.engine import simulate
from mr_sim.replay import replay
from mrs_testing.ros2_record import write_recorded_bag

TRUTH = {"C_post": 780.0, "C_pre": 40e3, "F_y0": 25.0, "F_ysat": 1500.0, "I_sat": 0.8, "tau": 4e-3}
NOISE_SEED = 0


@pytest.fixture(scope="module")
def run():
    scenario = load_scenario("fl_rig", duration=4.0).with_params("damper", **TRUTH)
    return scenario, simulate(scenario)


@pytest.fixture(scope="module")
def bag(run, tmp_path_factory):
    scenario, res = run
    path = tmp_path_factory.mktemp("bags") / "fl_rig"
    with BagWriter(path) as w:
        w.write_series(res.series, res.h, res.frames(scenario))
    return path


def errors_pct(result):
    return {n: 100.0 * (p["value"] / TRUTH[n] - 1.0) for n, p in result["parameters"].items()}


def test_noise_free_bag_gives_every_parameter_within_1_percent(bag):
    result = identify_damper([bag])
    assert set(result["parameters"]) == set(DEFAULT_PARAMS)
    assert all(abs(e) < 1.0 for e in errors_pct(result).values()), errors_pct(result)
    assert result["success"] and result["residual_rms"] < 1e-3 * result["bags"][0]["force_rms"]
    assert result["residual_rms_start"] > 10.0                  # the defaults were far off
    assert result["bags"][0]["alignment"] == "index" and result["bags"][0]["h"] == pytest.approx(1e-3, rel=1e-12)


def test_instrument_noise_keeps_every_estimate_within_3_standard_errors(run, tmp_path):
    scenario, res = run
    measured = instruments.measure_all(res.series, instruments.DAMPER_RIG, np.random.default_rng(NOISE_SEED))
    path = tmp_path / "noisy"
    with BagWriter(path) as w:
        w.write_series(measured, res.h, res.frames(scenario))
    result = identify_damper([path], input_filter_hz=50.0)
    z = {n: (p["value"] - TRUTH[n]) / p["stderr"] for n, p in result["parameters"].items()}
    assert all(abs(v) < 3.0 for v in z.values()), z
    for p in result["parameters"].values():
        assert p["ci95"][0] < p["value"] < p["ci95"][1]
    assert result["residual_rms"] == pytest.approx(instruments.LOAD_CELL.noise_rms, rel=0.3)
    unfiltered = identify_damper([path], params=["C_post"], start=TRUTH)
    assert abs(unfiltered["parameters"]["C_post"]["value"] - TRUTH["C_post"]) > 10 * unfiltered[
        "parameters"]["C_post"]["stderr"]                          # errors in variables without the filter


def test_a_bag_recorded_by_ros2_bag_record(run, tmp_path):
    scenario, res = run
    series = {t: res.series[t] for t in TOPICS}
    path = write_recorded_bag(tmp_path / "recorded", series, res.h, np.random.default_rng(7), res.frames(scenario))
    result = identify_damper([path])
    assert result["bags"][0]["alignment"] == "index"
    assert all(abs(e) < 1.0 for e in errors_pct(result).values()), errors_pct(result)


def test_lost_messages_are_aligned_in_time(run, tmp_path):
    scenario, res = run
    series = {t: res.series[t] for t in TOPICS}
    path = write_recorded_bag(tmp_path / "lossy", series, res.h, np.random.default_rng(7), res.frames(scenario),
                              latency_us=(0.0, 0.0), jitter_us=0.0,
                              lost={"damper/current_cmd": [1500], "damper/force": [2200, 2201]})
    result = identify_damper([path])
    assert result["bags"][0]["alignment"] == "time"
    assert all(abs(e) < 1.0 for e in errors_pct(result).values()), errors_pct(result)


def test_a_bag_without_the_damper_topics_is_refused_by_name(run, tmp_path, capsys):
    scenario, res = run
    path = tmp_path / "partial"
    with BagWriter(path) as w:
        w.write_series({t: res.series[t] for t in ("damper/force", "damper/displacement")}, res.h, {})
    with pytest.raises(MissingTopicsError, match="damper/velocity, damper/current_cmd"):
        identify_damper([path])
    assert cli.main(["identify", "damper", str(path)]) == 2
    err = capsys.readouterr().err
    assert "has no message on damper/velocity, damper/current_cmd" in err and "/damper/force" in err


def test_cli_json_fragment_and_plot(bag, tmp_path, capsys):
    frag, png = tmp_path / "damper.yaml", tmp_path / "fit.png"
    assert cli.main(["identify", "damper", str(bag), "--params", "C_post,F_ysat", "--start", "tau=4e-3,"
                     f"C_pre={TRUTH['C_pre']},F_y0={TRUTH['F_y0']},I_sat={TRUTH['I_sat']}", "--out", str(frag),
                     "--plot", str(png), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["parameters"]) == {"C_post", "F_ysat"} and out["fixed"]["tau"] == TRUTH["tau"]
    assert out["parameters"]["C_post"]["value"] == pytest.approx(TRUTH["C_post"], rel=1e-6)
    assert png.stat().st_size > 10_000
    # the fragment is a damper section: as a scenario's, and as a start
    section = yaml.safe_load(frag.read_text())["damper"]
    assert section["ros__parameters"]["model"] == "mr_dynamic"
    doc = {**yaml.safe_load(load_scenario("fl_rig").path.read_text()), "damper": section}
    damper = parse_scenario(doc, frag).nodes["damper"].params
    assert damper["F_ysat"] == pytest.approx(TRUTH["F_ysat"], rel=1e-6) and damper["tau"] == TRUTH["tau"]
    assert cli.main(["identify", "damper", str(bag), "--params", "F_y0", "--start", f"{frag},F_y0=30"]) == 0
    human = capsys.readouterr().out      # estimates with their intervals, the residual against the start's
    assert "F_y0" in human and "95 % CI [25, 25] N   (start 30)" in human and "(start model:" in human


def test_bad_requests_name_what_is_allowed(bag):
    with pytest.raises(ValueError, match="cannot fit x0; fittable parameters: k, m_f, C_pre"):
        identify_damper([bag], params=["x0"])
    with pytest.raises(ValueError, match="allowed: a preset"):
        identify_damper([bag], start="nonsense")
    with pytest.raises(ValueError, match="parameter 'C_post' = -1.0 is invalid; allowed: a finite float"):
        identify_damper([bag], start="C_post=-1")


def test_identify_kinds_and_the_actuator_alias():
    parser = cli.build_parser()
    for argv in (["identify", "actuator", "--duration", "2"], ["identify-actuator", "--duration", "2"]):
        args = parser.parse_args(argv)
        assert args.func is cli.cmd_identify_actuator and args.duration == 2.0 and args.backend == "sim"
    args = parser.parse_args(["identify", "strut", "a", "b", "--params", "mu,beta", "--start", "initial",
                              "--isothermal", "c"])
    assert args.func is cli.cmd_identify_strut and args.bags == ["a", "b"] and args.isothermal == ["c"]
    assert cli._names(args.params) == ["mu", "beta"]          # the strut verb itself: tests/test_identify_strut.py


def test_replay_runs_the_kernels_as_the_numpy_step(run):
    _, res = run
    inputs = {t: res.series[t][:300] for t in MRDamper.INPUTS}
    params = {"C_post": np.array([600.0, 700.0, 800.0]), "tau": np.array([2e-3, 3e-3, 4e-3])}
    compiled = replay(MRDamper(), params, inputs, res.h)["damper/force"]
    numpy = replay(MRDamper(), params, inputs, res.h, backend="numpy")["damper/force"]
    assert compiled.shape == (300, 3)
    np.testing.assert_allclose(compiled, numpy, rtol=1e-10, atol=1e-9)
