"""Bad input gives a clear error and a non-zero exit, and leaves no result behind."""

import pathlib

import pytest
import yaml

from mr_bringup.scenario import ScenarioError, load_scenario, resolve_path
from mrs_testing.graph_util import mrs, needs_install

BASE = yaml.safe_load(resolve_path("quarter_car_onoff").read_text())


def variant(tmp_path: pathlib.Path, node: str, **params) -> pathlib.Path:
    doc = yaml.safe_load(yaml.safe_dump(BASE))
    doc[node]["ros__parameters"].update(params)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


CASES = {
    "negative mass": (("plant", {"M_c": -300.0}), "M_c"),
    "alpha above 1": (("controller", {"alpha": 1.5}), "alpha"),
    "alpha below 0": (("controller", {"alpha": -0.1}), "alpha"),
    "unknown profile": (("road", {"profile": "cobblestones"}), "profile"),
    "unknown parameter": (("damper", {"C_pree": 1.0}), "C_pree"),
}


@pytest.mark.parametrize("case", CASES)
def test_loader_refuses(case, tmp_path):
    (node, params), key = CASES[case]
    with pytest.raises(ScenarioError) as err:
        load_scenario(str(variant(tmp_path, node, **params)))
    print(err.value)
    assert key in str(err.value) and ("allowed" in str(err.value) or "known" in str(err.value))


def test_missing_scenario_named():
    with pytest.raises(ScenarioError, match="unknown scenario 'nope'.*quarter_car_onoff"):
        load_scenario("nope")
    with pytest.raises(ScenarioError, match="does not exist"):
        load_scenario("/nonexistent/dir/x.yaml")


@needs_install
@pytest.mark.parametrize("verb", ["sim", "run"])
@pytest.mark.parametrize("case", ["negative mass", "alpha above 1", "unknown profile", "missing scenario"])
def test_cli_exits_nonzero_and_writes_nothing(verb, case, tmp_path, domain):
    if case == "missing scenario":
        scenario, key = "no_such_scenario", "unknown scenario"
    else:
        (node, params), key = CASES[case]
        scenario = str(variant(tmp_path, node, **params))
    bag = tmp_path / "out" / "bag"
    proc = mrs([verb, scenario, "--bag", str(bag), "--json"], domain, timeout=120, check=False)
    print(proc.stderr)
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert proc.stderr.startswith("error: ") and key in proc.stderr
    assert not (tmp_path / "out").exists()  # nothing half-written


@needs_install
def test_cli_bad_tool_arguments(domain):
    for args in (["road", "--profile", "gravel"], ["damper-fv", "--current", "3"], ["damper-fv", "--freq", "-1"]):
        proc = mrs([*args, "--json"], domain, timeout=60, check=False)
        assert proc.returncode == 2 and proc.stderr.startswith("error: "), (args, proc.stderr)


def test_graph_topology_checked(tmp_path):
    doc = yaml.safe_load(yaml.safe_dump(BASE))
    del doc["damper"]
    path = tmp_path / "no_damper.yaml"
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(ScenarioError, match="damper/force.*no node"):
        load_scenario(str(path))
    doc = yaml.safe_load(yaml.safe_dump(BASE))
    del doc["plant"]
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(ScenarioError, match="exactly one plant"):
        load_scenario(str(path))
