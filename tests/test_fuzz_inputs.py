"""Fuzzing: every block parameter and the scenario loader get random bad input; each is
refused with a reason naming what was wrong and what is allowed, and nothing is half-applied."""

from __future__ import annotations

import copy
import math
import pathlib

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mr_bringup.registry import ALTERNATIVES, NODE_KINDS
from mr_bringup.scenario import ScenarioError, find_scenario_dir, parse_scenario
from mr_core.block import ParameterError

KINDS = [*NODE_KINDS.items(), *((f"{section} ({exe})", kind) for (section, exe), kind in ALTERNATIVES.items())]
SPECS = sorted({(section, model, spec.name): (kind, spec) for section, kind in KINDS
                for model, cls in kind.models.items() for spec in cls.PARAMS}.items(), key=lambda kv: kv[0])
BASE = yaml.safe_load((find_scenario_dir() / "quarter_car_onoff.yaml").read_text())
FUZZ = pathlib.Path("fuzz.yaml")
SECTION_OF = {"road": "road", "plant": "plant", "damper": "damper", "controller": "controller"}


def bad_values(spec) -> st.SearchStrategy:
    """Values ``spec`` must refuse."""
    junk = st.one_of(st.none(), st.lists(st.integers(), min_size=2, max_size=3).map(lambda v: [v]),
                     st.dictionaries(st.text(max_size=3), st.integers(), min_size=1, max_size=2))
    if spec.kind == "str":
        return st.one_of(junk, st.floats(allow_nan=True), st.text(max_size=12).filter(
            lambda s: spec.choices and s not in spec.choices)) if spec.choices else st.one_of(junk, st.floats())
    if spec.kind == "bool":
        return st.one_of(junk, st.integers(), st.text(max_size=5))
    out_of_range = []
    if spec.lo is not None:
        out_of_range.append(st.floats(max_value=spec.lo, exclude_max=True, allow_nan=False, allow_infinity=False,
                                      min_value=spec.lo - 1e12).filter(lambda v: v < spec.lo))
    if spec.hi is not None:
        out_of_range.append(st.floats(min_value=spec.hi, exclude_min=True, allow_nan=False, allow_infinity=False,
                                      max_value=spec.hi + 1e12).filter(lambda v: v > spec.hi))
    return st.one_of(junk, st.sampled_from([math.nan, math.inf, -math.inf, "3.0", "8.0e6", True]), *out_of_range)


@pytest.mark.parametrize("key", [k for k, _ in SPECS], ids=["/".join(k) for k, _ in SPECS])
@settings(max_examples=25, deadline=None, database=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(data=st.data())
def test_every_parameter_refuses_bad_values_with_a_reason(key, data):
    section, model, name = key
    kind, spec = dict(SPECS)[key]
    value = data.draw(bad_values(spec))
    cls = kind.models[model]
    with pytest.raises(ParameterError) as err:
        spec.check(value, cls.NAME)
    message = str(err.value)
    assert f"'{name}'" in message and "allowed" in message, message
    block = cls()
    try:
        block.reset({})
    except ParameterError:  # a model with a required input (the CSV replay's file)
        return
    before = copy.deepcopy(block.params)
    with pytest.raises(ParameterError):
        block.reset({name: value})  # refused whole: the block keeps its parameters
    assert block.params.keys() == before.keys()
    assert all(np.array_equal(np.asarray(block.params[k]), np.asarray(v)) for k, v in before.items())


@settings(max_examples=40, deadline=None, database=None)
@given(gain=st.floats(min_value=0.0, max_value=1e5), bad=st.one_of(st.floats(min_value=1.01, max_value=1e6),
                                                                   st.just(math.nan)))
def test_runtime_parameter_changes_are_all_or_nothing(gain, bad):
    from mr_controllers.controller import Controller

    c = Controller()
    c.reset({"strategy": "linearised_skyhook", "D": 3000.0})
    before = dict(c.params)
    with pytest.raises(ParameterError):
        c.set_runtime_params({"D": gain, "alpha": bad})  # D is fine, alpha is not: neither is applied
    assert c.params == before


YAML_VALUES = st.recursive(st.one_of(st.none(), st.booleans(), st.integers(), st.floats(), st.text(max_size=8)),
                           lambda inner: st.one_of(st.lists(inner, max_size=3),
                                                   st.dictionaries(st.text(max_size=8), inner, max_size=3)),
                           max_leaves=8)


@settings(max_examples=300, deadline=None, database=None)
@given(doc=YAML_VALUES)
def test_scenario_loader_never_crashes_on_garbage(doc):
    try:
        parse_scenario({"graph": doc} if not isinstance(doc, dict) else doc, FUZZ)
    except ScenarioError as exc:
        assert "fuzz.yaml" in str(exc)


def _known(section: str) -> list[str]:
    kind = NODE_KINDS[section]
    model = BASE[section]["ros__parameters"].get("model", next(iter(kind.models)))
    return [s.name for s in kind.models[model].PARAMS + kind.node_params]


@settings(max_examples=400, deadline=None, database=None)
@given(data=st.data(), section=st.sampled_from(sorted(SECTION_OF)), value=YAML_VALUES)
def test_scenario_loader_refuses_mutated_scenarios_with_a_reason(data, section, value):
    key = data.draw(st.one_of(st.text(min_size=1, max_size=12), st.sampled_from(_known(section))))
    doc = copy.deepcopy(BASE)
    doc[section]["ros__parameters"][key] = value
    try:
        parse_scenario(doc, FUZZ)
    except ScenarioError as exc:
        assert "fuzz.yaml" in str(exc) and ("allowed" in str(exc) or "known" in str(exc)), str(exc)
