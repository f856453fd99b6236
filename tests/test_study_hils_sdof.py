"""The SDOF HILS study reproduces the thesis' Sec. 6.3.3 conclusions, and
``identify-actuator`` recovers the simulated rig's delay (Sec. 6.3.1, Fig. 6-5)."""

from __future__ import annotations

import json
import math
import pathlib

import numpy as np
import pytest

from mr_bringup.scenario import load_scenario
from mr_damper_model.dynamic_damper import MRDamper
from mr_damper_model.sine_response import sine_response
from mr_studies import hils_sdof
from mr_studies.common import param
from mrs_testing import golden_util
from mrs_testing.graph_util import mrs_json, needs_install

STRATEGIES = ("linearised", "linearised_skyhook", "onoff_skyhook")
# the thesis' own gain grids (Fig. 6-8): D in 1 kNs/m steps; I_max steps of at most 0.05 A
GAIN_STEP = {"linearised": 1000.0, "linearised_skyhook": 1000.0, "onoff_skyhook": 0.05}


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    return hils_sdof.run(tmp_path_factory.mktemp("hils_sdof"), duration=12.0, show_progress=False)


@pytest.mark.timeout(600)
def test_json_shape_and_files(study):
    for sim in ("ideal", "hils"):
        assert set(study[sim]) == set(STRATEGIES)
        for rows in study[sim].values():
            assert len(rows) >= 6 and all(set(r) == {"gain", "rms_acc", "rms_ws"} for r in rows)
    names = {pathlib.Path(p).name for p in study["plots"]}
    assert names == {"fig_6_8_conflict_hils.png", "fig_6_9_transmissibility.png", "fig_6_10_conflict_ideal_vs_hils.png"}
    assert all(pathlib.Path(p).stat().st_size > 10_000 for p in study["plots"])
    report = pathlib.Path(study["report"]).read_text()
    assert "Against the thesis" in report and "17.5 %" in report
    json.loads((pathlib.Path(study["report"]).parent / "hils_sdof.json").read_text())


def test_ch6_isolator_zero_field_damping_ratio_is_0_2():
    """Sec. 6.3: zeta = 0.2 at zero field: C_eq = E / (pi omega A^2) of a 0 A sine at 5 Hz, 5 mm."""
    for name in hils_sdof.SIMULATIONS.values():
        sc = load_scenario(name)
        damper = {s.name: param(sc, "damper", s.name) for s in MRDamper.PARAMS}
        r = sine_response(0.0, 5.0, 5.0, damper, cycles=3)
        c_eq = damper["force_scale"] * np.trapezoid(r["F"], r["x"]) / (math.pi * 2.0 * math.pi * 5.0 * 0.005 ** 2)
        zeta = c_eq / (2.0 * math.sqrt(param(sc, "plant", "K_iso") * param(sc, "plant", "M")))
        print(name, f"zeta = {zeta:.3f}")
        assert zeta == pytest.approx(0.2, abs=0.01)


@pytest.mark.timeout(600)
def test_optima_on_an_edge_are_named_in_the_report(study):
    report = pathlib.Path(study["report"]).read_text()
    edges = study["conclusions"]["optimum_on_edge"]
    for sim, row in edges.items():
        for s, edge in row.items():
            named = f"{hils_sdof.LABELS[s]} ({sim}: {edge} edge" in report
            assert named == bool(edge), (sim, s, edge)


@pytest.mark.timeout(600)
def test_actuator_dynamics_raise_rms_acceleration(study):
    c = study["conclusions"]
    for s in STRATEGIES:
        print(f"{s}: least RMS acc {c['optimum_rms_acc']['ideal'][s]:.3f} -> {c['optimum_rms_acc']['hils'][s]:.3f}, "
              f"mean {c['mean_rms_acc']['ideal'][s]:.3f} -> {c['mean_rms_acc']['hils'][s]:.3f} m/s^2")
        assert c["optimum_rms_acc"]["hils"][s] > c["optimum_rms_acc"]["ideal"][s]
        assert c["mean_rms_acc"]["hils"][s] > c["mean_rms_acc"]["ideal"][s]


@pytest.mark.timeout(600)
def test_ranking_and_optimum_gains_stay(study):
    c = study["conclusions"]
    print("ranking at 3.6 mm:", c["ranking_at_ws"], "\noptimum gains:", c["optimum_gain"],
          "\nregret of the HILS optimum in the idealised system [%]:", c["hils_optimum_regret_pct"])
    assert c["ranking_at_ws"]["ideal"] == c["ranking_at_ws"]["hils"] == ["linearised_skyhook", "onoff_skyhook",
                                                                          "linearised"]
    for s in STRATEGIES:
        assert abs(c["optimum_gain"]["hils"][s] - c["optimum_gain"]["ideal"][s]) <= GAIN_STEP[s] + 1e-9, s
        assert c["hils_optimum_regret_pct"][s] < 5.0, s
    assert c["hils_skyhook_vs_onoff_pct"] > 0 and c["hils_skyhook_vs_linearised_pct"] > c["hils_skyhook_vs_onoff_pct"]


@needs_install
@pytest.mark.timeout(300)
def test_identify_actuator_recovers_the_configured_delay(domain):
    for sets in ([], ["--set", "rig.transport_delay_s=0.002"]):
        r = mrs_json(["identify-actuator", "--duration", "12", *sets], domain)
        print(f"{' '.join(sets) or 'default rig'}: identified {r['delay_ms']:.3f} ms, configured "
              f"{r['configured_delay_ms']:.3f} ms, bandwidth {r['bandwidth_hz']:.1f} Hz")
        assert abs(r["delay_ms"] - r["configured_delay_ms"]) < 0.5
        assert r["delay_ms"] == pytest.approx(r["model_delay_ms"], abs=0.05)
        assert r["bandwidth_hz"] == pytest.approx(40.0, abs=2.0)
        assert {"f_hz", "magnitude", "phase_deg", "delay_ms", "coherence"} <= set(r["points"][0])
        if not sets:
            assert 5.5 < r["delay_ms"] < 7.0  # "approximately 6 ms" (Sec. 6.3.1)


@needs_install
@pytest.mark.timeout(300)
def test_identify_actuator_over_udp_equals_sim(domain, tmp_path):
    plot = tmp_path / "fig_6_5.png"
    udp = mrs_json(["identify-actuator", "--backend", "udp", "--duration", "10", "--plot", str(plot)], domain)
    sim = mrs_json(["identify-actuator", "--duration", "10"], domain)
    assert udp["delay_ms"] == pytest.approx(sim["delay_ms"], rel=1e-9)
    assert udp["bandwidth_hz"] == pytest.approx(sim["bandwidth_hz"], rel=1e-9)
    assert plot.stat().st_size > 10_000


def test_study_hils_sdof_equals_golden(study):
    """The study's JSON is the one recorded before the simulation core moved (tests/golden)."""
    golden_util.check("study_hils_sdof", study)
