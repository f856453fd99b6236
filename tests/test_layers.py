"""The import rule of each layer (docs/architecture.md), checked on every module of the workspace.

Blocks and the simulation core import no rclpy and no matplotlib; the engine imports no model package; the
node layer no model package either; nothing below the command line imports the studies, which add their verbs
through entry points.  Imports inside functions count too (they still load the module).
"""

from __future__ import annotations

import ast
import pathlib

import pytest

SRC = pathlib.Path(__file__).resolve().parent.parent / "ros_ws" / "src"
MODELS = {"road_profile", "suspension_plant", "mr_damper_model", "mr_controllers", "mr_estimation", "landing_impact",
          "hils_bridge"}
ROS = {"rclpy", "std_msgs", "geometry_msgs", "sensor_msgs", "diagnostic_msgs", "lifecycle_msgs", "rosgraph_msgs",
       "std_srvs", "builtin_interfaces", "rcl_interfaces", "launch", "launch_ros", "ament_index_python", "rosbag2_py"}
PLOTS = {"matplotlib"}
ABOVE = {"mr_runtime", "mr_bringup", "mr_studies"}
#: A block may find the files its package ships (a calibration table) through the ament index, which is
#: plain Python; nothing else of ROS.
SHARE = {"ament_index_python"}

#: layer -> the top-level modules it must not import
FORBIDDEN = {
    "core": ROS | PLOTS | MODELS | ABOVE | {"mr_sim", "mr_analysis"},
    "sim": ROS | PLOTS | MODELS | ABOVE | {"mr_analysis"},
    "block": (ROS - SHARE) | PLOTS | ABOVE,
    "node": PLOTS | {"mr_bringup", "mr_studies"},
    "tool": ROS | {"mr_bringup", "mr_studies"},
    "runtime": PLOTS | MODELS | {"mr_sim", "mr_analysis", "mr_bringup", "mr_studies"},
    "analysis": ROS | ABOVE,
    "studies": ROS | {"mr_runtime"},
    "bringup": {"mr_studies"},
}


def layer(package: str, module: pathlib.Path) -> str:
    """The layer of ``module`` (a file of ``package``)."""
    if package in MODELS:
        if module.stem.endswith("_node") or module.stem == "udp_rig_sim":
            return "node"  # the rclpy shells, and the rig simulator that the HILS graph starts beside them
        if module.stem.endswith(("_plots", "_tool")):
            return "tool"  # figures and command-line tools: may draw
        return "block"
    return {"mr_core": "core", "mr_sim": "sim", "mr_runtime": "runtime", "mr_analysis": "analysis",
            "mr_studies": "studies", "mr_bringup": "bringup"}[package]


def imported(path: pathlib.Path) -> set[str]:
    """Top-level names of every module ``path`` imports (absolute imports, anywhere in the file)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def modules():
    for package in sorted(p.name for p in SRC.iterdir() if (p / "package.xml").is_file()):
        for path in sorted((SRC / package / package).rglob("*.py")):
            yield package, path


def test_every_package_has_a_layer():
    packages = {p for p, _ in modules()}
    assert packages == MODELS | {"mr_core", "mr_sim", "mr_runtime", "mr_analysis", "mr_studies", "mr_bringup"}


@pytest.mark.parametrize("package, path", list(modules()), ids=lambda v: getattr(v, "name", v))
def test_module_keeps_its_layer_rule(package, path):
    kind = layer(package, path)
    bad = sorted(imported(path) & FORBIDDEN[kind])
    assert not bad, f"{path.relative_to(SRC)} ({kind} layer) imports {', '.join(bad)}; see docs/architecture.md"
