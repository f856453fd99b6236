"""`mrs valve-size`: the contracted JSON, Table 3-3 for the i23 preset, and the Fig. 3-13 plot."""

import pytest

from mrs_testing.graph_util import mrs, mrs_json, needs_install

pytestmark = [needs_install]
KEYS = {"stages", "wraps", "coil_width_mm", "gap_mm", "t_a_mm", "t_b_mm", "mean_diameter_mm", "delta", "turns",
        "B_s_T", "current_A", "power_W", "dP_mpa", "control_ratio", "reynolds", "tau_ms", "valve_mass_kg",
        "extra_fluid_mass_kg"}


def test_i23_json_and_plot(domain, tmp_path):
    out = mrs_json(["valve-size", "--preset", "i23", "--plot", str(tmp_path / "fig.png")], domain)
    assert KEYS <= set(out)
    assert (out["stages"], out["wraps"], out["turns"]) == (3, 12, 132)
    assert out["gap_mm"] == pytest.approx(0.59, rel=0.01)
    assert out["dP_mpa"] == pytest.approx(12.3, rel=0.03)
    assert (tmp_path / "fig.png").stat().st_size > 10_000


def test_unknown_preset(domain):
    proc = mrs(["valve-size", "--preset", "a380", "--json"], domain, check=False)
    assert proc.returncode == 2 and "i23" in proc.stderr
