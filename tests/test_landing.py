"""The MR landing gear as a node graph: graph = engine, engine = monolithic reference.

Scenario landing_i23_mr (Sec. 3.6.5 worst case: 473 kg, 2.43 m/s, 55 kPa).  The lockstep graph
(drop-test plant, strut, yield-stress controller, recorder in separate processes) equals the
offline engine over the first GRAPH_S of the impact (the strut's numpy step costs tens of ms at
batch one, so the whole drop is left to the engine); the engine's Jacobi exchange at the
scenario's 50 us step is within 2 % of the monolithic stiff reference (scipy Radau) on peak force
and maximum stroke; the MR strut is more efficient than the passive one (Eq. 2-1), and the valve
works near its design point (Sec. 3.6.2).
"""

import pytest

from mrs_testing.graph_util import mrs_json, needs_install

pytestmark = [needs_install]
GRAPH_S = "0.08"  # the first 80 ms of the impact (1600 exchange steps)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    from mr_bringup.runner import claim_domain_id

    out = tmp_path_factory.mktemp("landing")
    domain, lock = claim_domain_id()
    try:
        graph = mrs_json(["run", "landing_i23_mr", "--bag", str(out / "graph"), "--no-plots", "--duration", GRAPH_S],
                         domain, timeout=600)
        short = mrs_json(["sim", "landing_i23_mr", "--bag", str(out / "short"), "--no-plots", "--duration", GRAPH_S],
                         domain, timeout=600)
        offline = mrs_json(["sim", "landing_i23_mr", "--bag", str(out / "sim"), "--no-plots"], domain, timeout=600)
        reference = mrs_json(["drop", "--preset", "i23", "--strut", "mr"], domain, timeout=600)
        passive = mrs_json(["drop", "--preset", "i23", "--strut", "passive"], domain, timeout=600)
    finally:
        lock.close()
    return (graph, short), offline, reference, passive


@pytest.mark.graph
@pytest.mark.timeout(900)
def test_graph_equals_engine(runs):
    (graph, offline), _, _, _ = runs
    assert graph["steps"] == offline["steps"] == round(float(GRAPH_S) / 5e-5)
    for key, value in offline["metrics"].items():
        assert graph["metrics"][key] == pytest.approx(value, rel=1e-9, abs=0.0), key


@pytest.mark.timeout(900)
def test_engine_within_2_percent_of_monolithic_reference(runs):
    _, offline, reference, _ = runs
    for key in ("peak_force_N", "max_stroke_m"):
        err = offline["metrics"][key] / reference[key] - 1.0
        print(f"{key}: graph/engine {offline['metrics'][key]:.6g}, monolithic {reference[key]:.6g} ({err:+.3%})")
        assert abs(err) < 0.02


@pytest.mark.timeout(900)
def test_mr_strut_beats_passive_and_meets_valve_design(runs):
    _, _, mr, passive = runs
    print(f"efficiency: MR {mr['efficiency']:.3f}, passive (C_d 0.52) {passive['efficiency']:.3f}")
    assert mr["efficiency"] > passive["efficiency"]
    assert mr["peak_force_N"] < passive["peak_force_N"]
    assert mr["dP_max_mpa"] == pytest.approx(12.2, rel=0.05)  # Sec. 3.6.2: 12.2 MPa at 2e-3 m^3/s
    assert mr["Q_max_m3s"] == pytest.approx(2e-3, rel=0.05)
    assert set(mr) == {"peak_force_N", "max_stroke_m", "efficiency", "dP_max_mpa", "Q_max_m3s", "duration_s"}


@pytest.mark.timeout(300)
def test_soft_impact_ends_when_the_impact_energy_is_absorbed(domain):
    # Sec. 3.6.5 soft impact: 473 kg at 1 m/s; weight exceeds lift, so the tyre never lifts off
    soft = mrs_json(["drop", "--preset", "i23", "--strut", "mr", "--sink", "1", "--yield-kpa", "6"], domain)
    print("soft impact, 6 kPa:", soft)
    assert 0.0 < soft["duration_s"] < 0.5
    assert soft["peak_force_N"] < 0.5 * 14.5e3 and soft["efficiency"] > 0.8
