"""The block packages: one registry convention in every ``models.py``, and pure physics modules.

Every package's ``models.py`` exports ``MODELS`` (node kind -> {model name -> block class}) and
``NODE_PARAMS`` (node kind -> node-level parameters, kinds without any omitted), keyed by the
section names of :mod:`mr_bringup.registry`.  The physics modules (everything but the nodes, the
tools and the ``*_plots`` modules) load neither rclpy nor matplotlib.
"""

import importlib
import json
import pathlib
import subprocess
import sys

import pytest

from mr_bringup.registry import ALTERNATIVES, NODE_KINDS
from mr_core.block import Block, ParamSpec

SRC = pathlib.Path(__file__).resolve().parents[1] / "ros_ws" / "src"
KINDS = [*NODE_KINDS.items(), *((section, kind) for (section, _), kind in ALTERNATIVES.items())]
PACKAGES = sorted({kind.package for _, kind in KINDS})
NOT_PHYSICS = ("_node", "_tool", "_plots")  # ROS nodes, CLI tools and plots may load rclpy / matplotlib


@pytest.mark.parametrize("section, kind", KINDS, ids=[f"{s}-{k.executable}" for s, k in KINDS])
def test_node_kind_reads_its_package_registry(section, kind):
    models = importlib.import_module(f"{kind.package}.models")
    assert kind.models is models.MODELS[section]
    assert kind.node_params == models.NODE_PARAMS.get(section, ())


@pytest.mark.parametrize("package", PACKAGES)
def test_models_module_follows_the_convention(package):
    models = importlib.import_module(f"{package}.models")
    assert "Registry convention" in models.__doc__
    assert set(models.MODELS) == {section for section, kind in KINDS if kind.package == package}
    assert set(models.NODE_PARAMS) <= set(models.MODELS)
    for blocks in models.MODELS.values():
        assert blocks and all(isinstance(name, str) and issubclass(cls, Block) for name, cls in blocks.items())
    for specs in models.NODE_PARAMS.values():
        assert specs and all(isinstance(spec, ParamSpec) for spec in specs)


def test_physics_modules_load_neither_rclpy_nor_matplotlib():
    modules = sorted(f"{package}.{path.stem}" for package in PACKAGES
                     for path in (SRC / package / package).glob("*.py")
                     if path.stem != "__init__" and not path.stem.endswith(NOT_PHYSICS))
    assert "road_profile.psd_road" in modules and "mr_damper_model.valve_design" in modules
    paths = [str(p) for p in sorted(SRC.iterdir()) if (p / p.name / "__init__.py").is_file()]
    code = f"""
import importlib, json, sys
sys.path[:0] = {paths!r}
culprits = {{}}
for name in {modules!r}:
    importlib.import_module(name)
    for banned in ("rclpy", "matplotlib"):
        if banned in sys.modules:
            culprits.setdefault(banned, name)
print(json.dumps(culprits))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    culprits = json.loads(out.stdout.strip().splitlines()[-1])
    assert culprits == {}, f"first module that loaded each banned package: {culprits}"
