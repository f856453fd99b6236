"""The landing study reproduces Sec. 3.6.

Gap sweep optimum near 0.57 mm with dP_max near 12.2 MPa at Q_max near 2e-3 m^3/s (Sec. 3.6.2),
soft-impact optimum near 6 kPa (Sec. 3.6.5), MR efficiency above passive, and a lower bulk
modulus giving lower damping force and larger stroke (Fig. 3-17).  The sweeps run on the compiled
engine; its worst case agrees with the study's one monolithic Radau reference within 0.1 %.
"""

import pathlib

import pytest

from mr_studies import landing
from mrs_testing import golden_util


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    return landing.run(tmp_path_factory.mktemp("landing"), show_progress=False)


@pytest.mark.timeout(300)
def test_gap_sweep_optimum(result):
    g = result["gap_sweep"]
    print({k: v for k, v in g.items() if k != "points"})
    assert g["best_gap_mm"] == pytest.approx(0.57, abs=0.02)
    assert g["dP_max_mpa"] == pytest.approx(12.2, rel=0.05)
    assert g["Q_max_m3s"] == pytest.approx(2e-3, rel=0.05)
    forces = [p["peak_force_N"] for p in g["points"]]
    assert forces[0] > g["peak_force_N"] < forces[-1]  # an interior optimum


@pytest.mark.timeout(300)
def test_soft_impacts(result):
    print("soft", result["soft"]["best_yield_kpa"], "very soft", result["very_soft"]["best_yield_kpa"])
    assert result["soft"]["best_yield_kpa"] == pytest.approx(6.0, abs=2.0)
    assert result["very_soft"]["best_yield_kpa"] <= result["soft"]["best_yield_kpa"]


@pytest.mark.timeout(300)
def test_mr_beats_passive_and_bulk_modulus_trend(result):
    assert result["mr_worst_case"]["efficiency"] > result["passive"]["efficiency"]
    bulk = sorted(result["bulk_modulus"], key=lambda b: -b["bulk_gpa"])
    for stiffer, softer in zip(bulk, bulk[1:]):
        assert softer["peak_force_N"] < stiffer["peak_force_N"]
        assert softer["max_stroke_m"] > stiffer["max_stroke_m"]


@pytest.mark.timeout(300)
def test_outputs(result):
    assert {"gap_sweep", "soft", "very_soft", "passive", "mr_worst_case"} <= set(result)
    names = {pathlib.Path(p).name for p in result["plots"]}
    assert names == {"fig_3_12_gap_sweep.png", "fig_3_16_mr_vs_passive.png", "fig_3_17_bulk_modulus.png",
                     "fig_3_18_soft_impacts.png"}
    assert "0.57 mm" in pathlib.Path(result["report"]).read_text()


@pytest.mark.timeout(300)
def test_engine_against_the_radau_cross_check(result):
    """The one Radau reference of the worst case beside the engine's: within 0.1 % on peak force and stroke, 0.2 %
    on the valve's dP_max and Q_max; each result names its solver."""
    check = result["radau_cross_check"]
    print({k: round(v, 4) for k, v in check["engine_vs_radau_pct"].items()})
    assert check["engine"] == result["mr_worst_case"]
    for key, pct in check["engine_vs_radau_pct"].items():
        assert abs(pct) < (0.1 if key in ("peak_force_N", "max_stroke_m", "duration_s", "efficiency") else 0.2), key
        assert pct == pytest.approx(100.0 * (check["engine"][key] / check["radau"][key] - 1.0))
    assert set(result["solver_of"]) == {"gap_sweep", "soft", "very_soft", "bulk_modulus", "mr_worst_case", "passive",
                                        "radau_cross_check"}
    assert set(result["solver_of"].values()) <= set(result["solvers"]) and result["engine_h"] == 5e-5


@pytest.mark.timeout(300)
def test_study_landing_equals_golden(result):
    """The study's JSON is the one recorded before the simulation core moved (tests/golden)."""
    golden_util.check("study_landing", result)
