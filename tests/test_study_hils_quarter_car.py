"""The quarter-car HILS study reproduces the thesis' Sec. 6.4.3 conclusions (HILS simulation, short runs)."""

from __future__ import annotations

import json
import pathlib

import pytest

from mr_studies import hils_quarter_car as study_module

STRATEGIES = {"open_loop", "linearised", "linearised_modified_skyhook", "onoff_modified_skyhook"}
ROW = {"rms_body_acc", "rms_tyre_force", "rms_travel", "cba_improvement_pct", "wcf_improvement_pct",
       "sws_improvement_pct"}


DURATION = 10.0


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    # short runs and no further road records (each HILS run costs seconds: the spread is tested below on the
    # idealised simulation)
    return study_module.run(tmp_path_factory.mktemp("hils_qc"), duration=DURATION, show_progress=False,
                            spread_seeds={})


@pytest.mark.timeout(600)
def test_json_shape_files_and_report(study):
    for res in (study, study["ideal"]):
        assert set(res["operating_points"]) == STRATEGIES
        assert set(res["roads"]) == {"motorway", "principal"}
        for rows in res["roads"].values():
            assert set(rows) == STRATEGIES and all(ROW <= set(r) for r in rows.values())
            assert rows["linearised"]["cba_improvement_pct"] == 0.0
        assert 0.0 <= res["energy_input_fraction"] <= 1.0 and res["tracking_error_pct"] > 0.0
    names = {pathlib.Path(p).name for p in study["plots"]}
    assert names == {"fig_6_18_conflict_motorway.png", "fig_6_19_conflict_principal.png", "fig_6_20_improvement.png",
                     "fig_6_13_15_psd.png", "fig_6_16_17_force_tracking.png"}
    assert all(pathlib.Path(p).stat().st_size > 10_000 for p in study["plots"])
    report = pathlib.Path(study["report"]).read_text()
    assert "Table 6-1" in report and "Fig. 6-20" in report and "random record" in report
    assert study["seed_spread"] == {}
    json.dumps(study)


@pytest.mark.timeout(600)
def test_seed_spread_over_further_road_records(study):
    """The spread of the improvements over a road's records: its own (from the sweeps) and the further ones."""
    spread = study_module.seed_spread(study["ideal"], DURATION, {"motorway": (21, 31), "principal": ()},
                                      simulation="ideal")
    assert set(spread) == {"motorway"} and set(spread["motorway"]) == STRATEGIES
    for strategy, stats in spread["motorway"].items():
        for name, v in stats.items():
            assert v["min"] <= v["mean"] <= v["max"] and v["std"] >= 0.0, (strategy, name)
            if strategy != "linearised":
                own = study["ideal"]["roads"]["motorway"][strategy][name]
                assert v["min"] <= own <= v["max"]  # the study's own record is one of them
                assert v["max"] > v["min"]  # and the others differ from it
    assert all(v["std"] == 0.0 for v in spread["motorway"]["linearised"].values())  # the reference


@pytest.mark.timeout(600)
def test_sec_6_4_3_conclusions(study):
    c = study["conclusions"]
    print({k: v for k, v in c.items() if k != "onoff_alpha_at_fig_6_15"})
    for road, rows in study["roads"].items():
        print(road, {s: (round(v["cba_improvement_pct"], 1), round(v["wcf_improvement_pct"], 1),
                         round(v["sws_improvement_pct"], 1)) for s, v in rows.items()})
    assert c["open_loop_worst"]
    assert c["skyhook_better_than_linearised"]
    assert c["linearised_modified_skyhook_beats_onoff_on_motorway"]
    assert c["onoff_best_at_alpha_0"]
    assert c["linearised_modified_skyhook_optimum_same_on_both_roads"]
    assert c["onoff_optimum_moves"]
    assert c["linearised_modified_skyhook_keeps_advantage_on_principal"]
    assert c["onoff_loses_wcf_sws_on_principal"]
    # Fig. 6-17: the demand needs energy input for about a fifth of the run (thesis: 20 %)
    assert 0.1 < study["energy_input_fraction"] < 0.35


@pytest.mark.timeout(600)
def test_no_operating_point_on_an_edge_unless_the_report_says_so(study):
    """Each operating point on the edge of a swept range carries the note in its Table 6-1 row of the report."""
    lines = pathlib.Path(study["report"]).read_text().splitlines()
    for res in (study, study["ideal"]):
        for strategy, op in res["operating_points"].items():
            row = next(line for line in lines if line.startswith(f"| {study_module.LABELS[strategy]} |"))
            for point in (op, op["principal_optimum"]):
                note = f"{point['text']} (on the edge of {', '.join(point['on_edge'])})"
                assert (note in row) == bool(point["on_edge"]), (strategy, point, row)
