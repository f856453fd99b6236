"""Every package.xml declares what its package's Python code imports, under the right key.

Packages are discovered (every directory of ros_ws/src with a package.xml, setup.py or resource/ marker),
and so are their files (every .py file, launch files included, imports inside functions included).
A run-time import (any file outside the package's test/ directory) must be an ``exec_depend`` (or a
``depend``, which implies it); an import in test/ may also be a ``test_depend``. setup.py may use
setuptools, which the ament_python build type brings. A failure names the file, the line, the import and
the exact package.xml element to add.
"""

from __future__ import annotations

import ast
import configparser
import pathlib
import sys
import xml.etree.ElementTree as ElementTree
from collections import defaultdict
from dataclasses import dataclass

import pytest
from catkin_pkg.package import InvalidPackage, parse_package

ROOT = pathlib.Path(__file__).resolve().parents[1]
SRC = ROOT / "ros_ws" / "src"

# Imported top-level module -> the key that declares it in package.xml.
# Convention: a ROS package is declared by its package name, which is also its Python module name
# (ROS_PACKAGES). A third-party Python module is declared by its rosdep key from ros/rosdistro
# rosdep/python.yaml: `python3-<name>` where Debian/Ubuntu package it (note `yaml` -> python3-yaml),
# `python3-<pypi name>-pip` where only PyPI has it (rosdep then installs it with pip).
# A module that is in neither set fails the test: look its key up in rosdep/python.yaml, add it here.
ROS_PACKAGES = frozenset({
    "ament_index_python", "builtin_interfaces", "diagnostic_msgs", "geometry_msgs", "launch", "launch_ros",
    "lifecycle_msgs", "rcl_interfaces", "rclpy", "rosbag2_py", "rosgraph_msgs", "sensor_msgs", "std_msgs",
    "std_srvs",
})
THIRD_PARTY = {
    "catkin_pkg": "python3-catkin-pkg",
    "cryptography": "python3-cryptography",
    "distributed": "python3-distributed-pip",  # PyPI (Dask distributed); no rosdep key yet
    "foxglove": "python3-foxglove-sdk-pip",  # PyPI (foxglove-sdk)
    "hypothesis": "python3-hypothesis",
    "lz4": "python3-lz4",
    "matplotlib": "python3-matplotlib",
    "numba": "python3-numba",
    "numpy": "python3-numpy",
    "psutil": "python3-psutil",
    "pyarrow": "python3-pyarrow-pip",  # PyPI (ros/rosdistro python.yaml has no pyarrow key yet)
    "pytest": "python3-pytest",
    "rosbags": "python3-rosbags-pip",  # PyPI only
    "scipy": "python3-scipy",
    "tqdm": "python3-tqdm",
    "yaml": "python3-yaml",  # PyYAML
    "zstandard": "python3-zstandard",
}
BUILD_TYPE_PROVIDED = frozenset({"setuptools"})  # ament_python builds with setuptools: setup.py needs no entry
SKIP_DIRS = frozenset({"__pycache__", "build", "install", "log"})


def package_dirs() -> list[pathlib.Path]:
    return sorted(p for p in SRC.iterdir() if p.is_dir() and not p.name.startswith(".") and (
        (p / "package.xml").is_file() or (p / "setup.py").is_file() or (p / "resource").is_dir()))


PACKAGE_DIRS = package_dirs()
FIRST_PARTY = frozenset(p.name for p in PACKAGE_DIRS)


def load(pkg_dir: pathlib.Path):
    """The parsed and validated package.xml (as colcon's catkin_pkg reads it), or fail saying why."""
    xml = pkg_dir / "package.xml"
    if not xml.is_file():
        pytest.fail(f"{rel(pkg_dir)} has no package.xml: every package needs one (format 3, build_type "
                    "ament_python; copy the header of another package's)", pytrace=False)
    try:
        return parse_package(str(xml), warnings=[])
    except InvalidPackage as exc:
        pytest.fail(f"{rel(xml)} is rejected by catkin_pkg (colcon would treat it as a plain python "
                    f"package): {exc}", pytrace=False)


def rel(path: pathlib.Path) -> str:
    return str(path.relative_to(ROOT))


@dataclass(frozen=True)
class Import:
    file: pathlib.Path
    line: int
    module: str  # top-level module name

    def where(self) -> str:
        return f"{rel(self.file)}:{self.line}"


def python_files(pkg_dir: pathlib.Path):
    for path in sorted(pkg_dir.rglob("*.py")):
        parts = path.relative_to(pkg_dir).parts
        if not any(part in SKIP_DIRS or part.startswith(".") or part.endswith(".egg-info") for part in parts):
            yield path


def imports(path: pathlib.Path):
    """Absolute imports of a file (function-level ones too); relative imports are the package's own."""
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield Import(path, node.lineno, alias.name.partition(".")[0])
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield Import(path, node.lineno, node.module.partition(".")[0])


def is_local(imp: Import) -> bool:
    """A module next to the importing file (a test helper beside its tests, for instance)."""
    here = imp.file.parent
    return (here / f"{imp.module}.py").is_file() or (here / imp.module / "__init__.py").is_file()


def required_key(imp: Import, pkg_name: str) -> str | None:
    """The package.xml key an import needs (None: stdlib, the package itself or local); KeyError: unknown."""
    m = imp.module
    if m in sys.stdlib_module_names or m == pkg_name or is_local(imp):
        return None
    if imp.file.name == "setup.py" and m in BUILD_TYPE_PROVIDED:
        return None
    if m in FIRST_PARTY or m in ROS_PACKAGES:
        return m
    return THIRD_PARTY[m]


def names(deps) -> set[str]:
    return {d.name for d in deps}


@pytest.mark.parametrize("pkg_dir", PACKAGE_DIRS, ids=lambda p: p.name)
def test_package_xml_is_valid(pkg_dir):
    """catkin_pkg accepts the package.xml (so `colcon list` shows ros.ament_python); no key is declared twice."""
    pkg = load(pkg_dir)
    xml = rel(pkg_dir / "package.xml")
    assert pkg.name == pkg_dir.name, f"{xml}: <name>{pkg.name}</name> differs from the directory name"
    assert str(pkg.package_format) == "3", f"{xml}: use <package format=\"3\">"
    assert pkg.get_build_type() == "ament_python", f"{xml}: <export><build_type> must be ament_python"
    problems = []
    for tag in ("depend", "exec_depend", "build_depend", "test_depend"):
        seen = defaultdict(int)
        for key in _elements(pkg_dir / "package.xml", tag):
            seen[key] += 1
        problems += [f"{xml}: <{tag}>{k}</{tag}> is declared {n} times" for k, n in seen.items() if n > 1]
    # REP 140: a test_depend must not repeat a key the package already depends on.
    problems += [f"{xml}: <test_depend>{k}</test_depend> repeats a run dependency: remove it"
                 for k in sorted(names(pkg.test_depends) & names(pkg.exec_depends))]
    if problems:
        pytest.fail("\n".join(problems), pytrace=False)


def _elements(xml: pathlib.Path, tag: str) -> list[str]:
    return [(e.text or "").strip() for e in ElementTree.parse(xml).getroot().findall(tag)]


@pytest.mark.parametrize("pkg_dir", PACKAGE_DIRS, ids=lambda p: p.name)
def test_imports_are_declared(pkg_dir):
    """Each first-party, ROS and third-party import of the package is declared in its package.xml."""
    pkg = load(pkg_dir)
    xml = rel(pkg_dir / "package.xml")
    run_keys = names(pkg.exec_depends)
    test_keys = run_keys | names(pkg.test_depends)
    missing: dict[tuple[str, str], list[Import]] = defaultdict(list)
    unknown: list[Import] = []
    for path in python_files(pkg_dir):
        in_test = path.relative_to(pkg_dir).parts[0] == "test"
        for imp in imports(path):
            try:
                key = required_key(imp, pkg.name)
            except KeyError:
                unknown.append(imp)
                continue
            if key is not None and key not in (test_keys if in_test else run_keys):
                missing[("test_depend" if in_test else "exec_depend", key)].append(imp)
    problems = [f"{imp.where()}: imports '{imp.module}', which is not stdlib, first-party (ros_ws/src), a known "
                "ROS package or in THIRD_PARTY: add its rosdep key (rosdistro rosdep/python.yaml) to the table "
                "in tests/test_package_deps.py" for imp in unknown]
    for (tag, key), imps in sorted(missing.items()):
        problems.append(f"{xml} lacks <{tag}>{key}</{tag}>, needed by:")
        problems += [f"    {imp.where()}: import {imp.module}" for imp in imps]
    if problems:
        pytest.fail("\n".join(problems), pytrace=False)


def test_first_party_dependencies_are_acyclic():
    """colcon orders packages by all their declared dependencies: a cycle among them stops every build."""
    graph = {}
    for pkg_dir in PACKAGE_DIRS:
        if (pkg_dir / "package.xml").is_file():
            pkg = parse_package(str(pkg_dir / "package.xml"), warnings=[])
            deps = names(pkg.build_depends) | names(pkg.exec_depends) | names(pkg.test_depends)
            graph[pkg.name] = sorted(deps & FIRST_PARTY)
    cycles, state = [], {}  # state: 1 = on the current path, 2 = done

    def visit(name, path):
        state[name] = 1
        for dep in graph.get(name, ()):
            if state.get(dep) == 1:
                cycles.append(" -> ".join(path[path.index(dep):] + [dep]))
            elif dep not in state:
                visit(dep, path + [dep])
        state[name] = 2

    for name in sorted(graph):
        if name not in state:
            visit(name, [name])
    if cycles:
        pytest.fail("package.xml dependency cycle(s) (break them by moving code down a layer):\n"
                    + "\n".join(cycles), pytrace=False)


def test_pytest_pythonpath_lists_every_package():
    """The tests import the working tree: pytest.ini's ``pythonpath`` has every package directory."""
    ini = configparser.ConfigParser()
    ini.read(ROOT / "pytest.ini")
    listed = set(ini.get("pytest", "pythonpath", fallback="").split())
    missing = sorted(rel(p) for p in PACKAGE_DIRS if rel(p) not in listed)
    if missing:
        pytest.fail("pytest.ini: add to `pythonpath`: " + " ".join(missing), pytrace=False)
