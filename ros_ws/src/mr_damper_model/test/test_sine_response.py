"""The sinusoidal damper test behind ``mrs damper-fv`` (thesis Fig. 2-7)."""

import numpy as np
import pytest

from mr_damper_model.sine_response import sine_response, summary
from mr_damper_model.sine_response_plots import plot_loops


def test_last_cycle_is_closed():
    r = sine_response(1.0, 7.0, 3.0, cycles=3)
    assert set(r) == {"t", "x", "v", "F"}
    assert all(a.shape == r["t"].shape for a in r.values())
    assert r["t"][-1] - r["t"][0] == pytest.approx(1.0 / 7.0)
    assert r["x"][-1] == pytest.approx(r["x"][0], abs=1e-12)
    assert np.max(np.diff(r["t"])) <= 1e-4 + 1e-15


def test_summary_matches_viscous_energy():
    """With no yield force the valve is linear: E ~ pi C_post omega A^2 (series k, m_f negligible at 5 Hz)."""
    r = sine_response(2.0, 5.0, 5.0, params={"F_y0": 0.0, "F_ysat": 0.0, "C_post": 700.0})
    s = summary(r)
    omega, amp = 2.0 * np.pi * 5.0, 5e-3
    print("viscous-only summary:", s, "expected energy", np.pi * 700.0 * omega * amp ** 2)
    assert s["energy_per_cycle_J"] == pytest.approx(np.pi * 700.0 * omega * amp ** 2, rel=0.01)
    assert s["max_velocity_mps"] == pytest.approx(omega * amp)
    assert s["max_force_N"] == pytest.approx(-s["min_force_N"], rel=1e-6)
    assert s["max_force_N"] == pytest.approx(700.0 * omega * amp, rel=0.02)


def test_summary_at_fig_2_7_conditions():
    s = summary(sine_response(1.0, 10.0, 2.0))
    print("1 A, 10 Hz, 2 mm:", s)
    assert s["energy_per_cycle_J"] > 0.0
    assert 1000.0 < s["max_force_N"] < 2500.0


@pytest.mark.parametrize("args, match", [
    ((2.5, 10.0, 2.0), "current"), ((-0.1, 10.0, 2.0), "current"),
    ((1.0, 0.0, 2.0), "freq"), ((1.0, 250.0, 2.0), "freq"),
    ((1.0, 10.0, 0.0), "amp"), ((1.0, 10.0, 60.0), "amp"),
])
def test_bad_inputs_raise(args, match):
    with pytest.raises(ValueError, match=match):
        sine_response(*args)


def test_bad_cycles_and_step_raise():
    with pytest.raises(ValueError, match="cycles"):
        sine_response(1.0, 10.0, 2.0, cycles=0)
    with pytest.raises(ValueError, match="h ="):
        sine_response(1.0, 10.0, 2.0, h=0.0)


def test_plot_loops_writes_png_without_pyplot_state(tmp_path):
    import matplotlib.pyplot as plt

    path = tmp_path / "loops.png"
    plot_loops(sine_response(1.0, 10.0, 2.0, cycles=2), path, "RD-1005-3 model, 1 A, 10 Hz, 2 mm")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert plt.get_fignums() == []
