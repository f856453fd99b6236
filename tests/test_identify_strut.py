"""Model updating of the Ch. 4 strut from bags (``mrs identify strut``) and ``mrs study ch4`` on its short programme.

The study runs the short Ch. 4 programme (quick_programmes: quasi-steady steps, a velocity step, stationary
increments, the half sine, a current step) with the truth, records the bags and identifies the six parameters
and the charge from the initial model.  Must show: noise-free bags give every parameter within 1 % (here to
rounding); with the thesis' instruments (seed ch4.NOISE_SEED) every estimate is within 3 standard errors; a bag
without the strut topics is refused by name; bags shaped as ``ros2 bag record`` writes them are read as ours;
the current steps' time constants are the thesis' (field 1.8 ms; overall about 2.5 ms, ours 2.6).
"""

import json
import pathlib

import numpy as np
import pytest

from mr_analysis.bags import BagWriter, read_bag
from mr_bringup import cli
from mr_damper_model import strut_identify_tool as ident
from mr_studies import ch4
from mrs_testing.ros2_record import write_recorded_bag


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("ch4")
    return out, ch4.run(out, quick=True, show_progress=False)


def bags(result) -> dict:
    return {t["name"]: t["bag"] for t in result["tests"]}


def truth_runs(result) -> dict:
    """The recorded (noise-free) series of the study's bags, as ch4.record takes them."""
    runs = {}
    for name, bag in bags(result).items():
        data = read_bag(bag)
        t = data["landing/pressure_fluid"][0]
        runs[name] = {"series": {k: v for k, (_, v) in data.items()}, "h": float(np.median(np.diff(t)))}
    return runs


@pytest.mark.timeout(600)
def test_noise_free_bags_give_every_parameter_within_1_percent(study):
    out, result = study
    assert set(result["identified"]) == set(ident.DEFAULT_PARAMS)
    for name, p in result["identified"].items():
        assert p["value"] == pytest.approx(p["truth"], rel=0.01), name
        assert p["thesis"] == p["truth"]                   # the virtual machine's strut has Ch. 4's values
    assert result["identified"]["beta"]["initial"] == 1.7e9 and result["identified"]["tau"]["initial"] == 0.0
    doc = json.loads((out / "ch4.json").read_text())
    assert {"identified", "time_constant_ms", "tests"} <= set(doc)
    assert len(doc["plots"]) == 5 and all(pathlib.Path(p).stat().st_size > 10_000 for p in doc["plots"])


@pytest.mark.timeout(600)
def test_time_constants_of_the_current_step(study):
    tc = study[1]["time_constant_ms"]
    assert tc["field"] == pytest.approx(1.8, abs=0.01)        # the Eq. 4-2 lag of the preset
    assert 2.3 < tc["overall"] < 2.9                          # thesis 2.5 ms, with the fluid's compressibility


@pytest.mark.timeout(600)
def test_instrument_noise_keeps_every_estimate_within_3_standard_errors(study, tmp_path):
    _, result = study
    progs = ch4.quick_programmes()
    runs = ch4.record(truth_runs(result), tmp_path, noise=True, seed=ch4.NOISE_SEED)
    fit = ch4.identify(progs, runs)
    assert fit["residual_rms"] == pytest.approx(ch4.CHANNELS["landing/pressure_fluid"].noise_rms, rel=0.1)
    for name, p in fit["parameters"].items():
        z = (p["value"] - ch4.TRUTH[name]) / p["stderr"]
        assert abs(z) < 3.0, (name, p, z)
        assert p["ci95"][0] < p["value"] < p["ci95"][1]


@pytest.mark.timeout(600)
def test_bags_recorded_by_ros2_bag_record_are_read_as_ours(study, tmp_path):
    _, result = study
    paths = []
    for name, run in truth_runs(result).items():
        series = {t: run["series"][t] for t in ident.REQUIRED + (ident.RATE,)}
        paths.append(write_recorded_bag(tmp_path / name, series, run["h"], np.random.default_rng(3), {}))
    tests = [ident.load_test(p, isothermal=p.name == "stationary") for p in paths]
    ours = {t.name: t for t in (ident.load_test(b, isothermal=n == "stationary") for n, b in bags(result).items())}
    for test in tests:
        assert test.h == pytest.approx(ours[test.name].h, rel=1e-3)
        assert test.pressure_fluid == pytest.approx(ours[test.name].pressure_fluid, rel=0, abs=0)
    fit = ident.identify_tests(tests, ("mu", "tau_y_1A"), {**ident.THESIS_MODEL, "mu": 0.13, "tau_y_1A": 40e3})
    for name in ("mu", "tau_y_1A"):
        assert fit["parameters"][name]["value"] == pytest.approx(ident.THESIS_MODEL[name], rel=0.01)


def test_a_bag_without_the_strut_topics_is_refused_by_name(tmp_path, capsys):
    path = tmp_path / "rig"
    with BagWriter(path) as writer:
        writer.write_series({"landing/strut_displacement": np.zeros(20), "landing/strut_force": np.zeros(20)},
                            1e-3, {})
    assert cli.main(["identify", "strut", str(path)]) == 2
    err = capsys.readouterr().err
    for topic in ("landing/current_cmd", "landing/pressure_fluid", "landing/pressure_gas"):
        assert topic in err
    assert "landing/strut_displacement" in err                 # what the bag does have


@pytest.mark.timeout(600)
def test_cli_json_fragment_and_plot(study, tmp_path, capsys):
    _, result = study
    paths = bags(result)
    frag, png = tmp_path / "strut.yaml", tmp_path / "fit.png"
    args = ["identify", "strut", *[str(p) for n, p in paths.items() if n != "stationary"], "--isothermal",
            str(paths["stationary"]), "--params", "mu,P_a0", "--start", "thesis", "--out", str(frag),
            "--plot", str(png), "--json"]
    assert cli.main(args) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["parameters"]["mu"]["value"] == pytest.approx(0.14, rel=1e-6)
    assert png.stat().st_size > 10_000
    text = frag.read_text()
    assert "strut:" in text and "viscosity:" in text and "P_a0:" in text
    assert cli.main(["identify", "strut", str(paths["stationary"]), "--params", "mu,zeta"]) == 2
    assert "unknown zeta; allowed: mu, tau_y_1A, beta, v_a0, m, tau, P_a0" in capsys.readouterr().err
