"""Scenario files (DESIGN 5): one YAML in ROS 2 params-file form plus a ``graph:`` section.

```yaml
graph:
  description: quarter car on a motorway, passive damper
  mode: lockstep            # or realtime
  h: 0.001                  # exchange step, s
  duration: 30.0            # s
  seed: 1                   # optional: given to every block with a `seed` parameter
  nodes:                    # optional: section -> package/executable (defaults below); a drop-in
    damper: mr_damper_model/mr_damper_node   # replacement, e.g. hils_bridge/hils_bridge_node, swaps the node
  companions:               # optional: section -> package/executable started beside that node with
    damper: hils_bridge/udp_rig_sim          # its params file (e.g. the UDP rig target of the bridge)
  analysis: {skip_s: 2.0}   # metrics ignore the start-up transient
  process: composed         # optional (DESIGN 4): composed (default) | per-node | {controller: own, ...}
  remap:                    # optional: node -> {its block's topic: the graph topic}, as ROS remapping
    controller: {plant/body_velocity: estimator/body_velocity}   # (the truth stays on plant/body_velocity)
road:
  ros__parameters: {model: psd, profile: motorway}
plant:
  ros__parameters: {model: quarter_car}
...
```

The same file drives ``mrs run`` (the ROS graph, composed in one container or one process per node)
and ``mrs sim`` (the offline engine).
Loading validates everything first: a bad file raises :class:`ScenarioError` naming the file,
the key, the bad value and what is allowed, and nothing is run.
"""

from __future__ import annotations

import contextlib
import copy
import math
import pathlib
from contextvars import ContextVar
from dataclasses import dataclass, field, replace
from typing import Any

import yaml

from mr_bringup.registry import ALTERNATIVES, NODE_KINDS, NodeKind
from mr_core.block import Block, ParameterError, check_remap, did_you_mean, resolve_params
from mr_core.node_params import SCENARIO_NODE_PARAMS
from mr_sim.graph import Wired

SCENARIO_DIR = pathlib.Path(__file__).resolve().parent.parent / "config" / "scenarios"
GRAPH_KEYS = {"description", "mode", "h", "duration", "seed", "nodes", "companions", "analysis", "process",
              "allow_mismatch", "remap"}
MODES = ("lockstep", "realtime")
PROCESS_LAYOUTS = ("composed", "per-node")


class ScenarioError(ValueError):
    """A scenario that cannot be run, with the reason."""


@dataclass
class NodeSpec(Wired):
    """One node of the graph: what runs, its block, validated parameters and topic remapping (``graph.remap``)."""

    name: str
    kind: NodeKind
    package: str
    executable: str
    model: str
    params: dict
    remap: dict = field(default_factory=dict)  # block topic -> graph topic (only the renamed ones)

    @property
    def block_cls(self) -> type[Block]:
        return self.kind.models[self.model]

    @property
    def role(self) -> str:
        return self.kind.role


@dataclass
class Scenario:
    name: str
    path: pathlib.Path
    mode: str
    h: float
    duration: float
    nodes: dict[str, NodeSpec]
    description: str = ""
    analysis: dict = field(default_factory=dict)
    companions: dict[str, tuple[str, str]] = field(default_factory=dict)  # section -> (package, executable)
    process: str = "composed"  # DESIGN 4: "composed" (one container) or "per-node"
    own_process: frozenset = frozenset()  # nodes that leave the container for a process of their own

    def with_process(self, process: str | None = None, own=()) -> Scenario:
        """A copy with another process layout (``--process``, ``--own-process``)."""
        return replace(self, process=process or self.process, own_process=self.own_process | set(own))

    @property
    def steps(self) -> int:
        return int(round(self.duration / self.h))

    @property
    def skip_s(self) -> float:
        return float(self.analysis.get("skip_s", 2.0))

    def with_params(self, node: str, **params) -> Scenario:
        """A copy with ``params`` merged into ``node``'s (validated like the file's values)."""
        spec = self.nodes[node]
        merged = {**spec.params, **params}
        try:
            resolve_params(spec.block_cls.PARAMS, {k: v for k, v in merged.items()
                                                   if k not in {s.name for s in spec.kind.node_params}},
                           f"{self.name}: {node} ({spec.model})")
        except ParameterError as exc:
            raise ScenarioError(str(exc)) from None
        nodes = {**self.nodes, node: replace(spec, params=merged)}
        return replace(self, nodes=nodes)

    def topics(self) -> list[str]:
        """Every data topic the graph publishes, in node order."""
        return [t for spec in self.nodes.values() for t in spec.outputs]


def scenario_names(directory: pathlib.Path | None = None) -> list[str]:
    """Names of the shipped scenarios."""
    return sorted(p.stem for p in (directory or find_scenario_dir()).glob("*.yaml"))


def find_scenario_dir() -> pathlib.Path:
    """The shipped scenarios: the installed share directory, else the source tree."""
    try:
        from ament_index_python.packages import get_package_share_directory

        installed = pathlib.Path(get_package_share_directory("mr_bringup")) / "config" / "scenarios"
        if installed.is_dir():
            return installed
    except Exception:  # not installed (source-tree use): fall back to the source directory
        pass
    return SCENARIO_DIR


def resolve_path(name_or_path: str) -> pathlib.Path:
    """A scenario name (shipped) or a path to a YAML file."""
    p = pathlib.Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        if not p.is_file():
            raise ScenarioError(f"scenario file '{p}' does not exist")
        return p
    directory = find_scenario_dir()
    candidate = directory / f"{name_or_path}.yaml"
    if not candidate.is_file():
        names = scenario_names(directory)
        raise ScenarioError(
            f"unknown scenario '{name_or_path}'{did_you_mean(name_or_path, names)}; shipped scenarios: "
            f"{', '.join(names)} (see 'mrs list'; or give a path to a .yaml file)")
    return candidate


@dataclass(frozen=True)
class Override:
    """One command-line override ``--set SECTION.KEY=VALUE``: a node's parameter (``controller.I_max=0.3``) or a
    ``graph:`` key (``graph.duration=10``), applied to the scenario document before it is validated, so a bad
    value gets the message the same value in the YAML file gets."""

    section: str
    key: str
    value: Any
    text: str  # as given, for messages


def parse_value(text: str) -> Any:
    """A command-line value as YAML reads it, but numbers in any notation (``8e6`` too) as numbers."""
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return text
    if isinstance(value, str):
        try:
            return int(value) if value.lstrip("+-").isdigit() else float(value)
        except ValueError:
            return value
    return value


def split_item(text: str, option: str, expected: str, empty_value: bool = True) -> tuple[str, str, str]:
    """``SECTION.KEY=VALUE``, an item of ``option`` (``--set``, ``--vary``), as ``(section, key, value text)``; a
    malformed item (or an empty value, unless ``empty_value``) raises :class:`ScenarioError` saying ``expected``."""
    target, sep, value = text.partition("=")
    section, dot, key = target.strip().partition(".")
    value = value.strip()
    if not sep or not dot or not section or not key or not (value or empty_value):
        raise ScenarioError(f"{option} {text!r}: expected {expected}")
    return section, key, value


def parse_override(text: str) -> Override:
    """``SECTION.KEY=VALUE`` as an :class:`Override`; a malformed item raises :class:`ScenarioError`."""
    section, key, value = split_item(text, "--set", "NODE.PARAM=VALUE (e.g. controller.I_max=0.3) or "
                                     "graph.KEY=VALUE (e.g. graph.duration=10)")
    return Override(section, key, parse_value(value), text)


def apply_overrides(doc: dict, overrides, path, strict: bool = True) -> dict:
    """A copy of the scenario document ``doc`` with ``overrides`` set.  ``strict``: an override for a node the
    scenario does not have is refused (else skipped: a study applies the user's overrides to every scenario it
    loads that has the node)."""
    doc = copy.deepcopy(doc)
    for o in overrides:
        if o.section == "graph":
            doc.setdefault("graph", {})
            doc["graph"] = {**(doc["graph"] or {}), o.key: o.value}
        elif isinstance(doc.get(o.section), dict) and isinstance(doc[o.section].get("ros__parameters", {}), dict):
            section = doc[o.section]
            section["ros__parameters"] = {**(section.get("ros__parameters") or {}), o.key: o.value}
        elif strict:
            nodes = [k for k in doc if k != "graph"]
            raise ScenarioError(f"--set {o.text}: scenario {path} has no node '{o.section}'; its nodes: "
                                f"{', '.join(nodes)} (or graph.KEY){did_you_mean(o.section, nodes)}")
    return doc


#: Overrides in force for every scenario loaded in this context (``mrs study --set``): see :func:`overriding`.
_CONTEXT_OVERRIDES: ContextVar[tuple[Override, ...]] = ContextVar("mrs_overrides", default=())


@contextlib.contextmanager
def overriding(overrides):
    """Apply ``overrides`` to every scenario :func:`load_scenario` loads in this context that has their node."""
    token = _CONTEXT_OVERRIDES.set(tuple(overrides))
    try:
        yield
    finally:
        _CONTEXT_OVERRIDES.reset(token)


def load_scenario(name_or_path: str, mode: str | None = None, duration: float | None = None,
                  overrides=()) -> Scenario:
    """Load and validate a scenario; ``mode`` and ``duration`` override the file's values, ``overrides``
    (:class:`Override`, ``--set``) its parameters and graph keys."""
    path = resolve_path(name_or_path)
    try:
        doc = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{path}: not valid YAML: {exc}") from None
    if isinstance(doc, dict):
        doc = apply_overrides(doc, _CONTEXT_OVERRIDES.get(), path, strict=False)
        doc = apply_overrides(doc, overrides, path)
    try:
        return parse_scenario(doc, path, mode, duration)
    except ScenarioError as exc:
        given = [*_CONTEXT_OVERRIDES.get(), *overrides]
        if given:
            raise ScenarioError(f"{exc} (command-line overrides: {', '.join('--set ' + o.text for o in given)})") \
                from None
        raise


def parse_scenario(doc: dict, path: pathlib.Path, mode=None, duration=None) -> Scenario:
    """Validate a scenario document (the parsed YAML); any defect raises :class:`ScenarioError`."""
    if not isinstance(doc, dict) or "graph" not in doc:
        raise ScenarioError(f"{path}: a scenario needs a 'graph:' section and one section per node")
    graph = doc["graph"] or {}
    where = f"{path}: graph"
    if not isinstance(graph, dict):
        raise ScenarioError(f"{where}: must be a mapping")
    unknown = set(graph) - GRAPH_KEYS
    if unknown:
        raise ScenarioError(
            f"{where}: unknown key(s) {', '.join(sorted(unknown))}; allowed: {', '.join(sorted(GRAPH_KEYS))}")
    mode = mode or graph.get("mode", "lockstep")
    if mode not in MODES:
        raise ScenarioError(f"{where}.mode = {mode!r} is invalid; allowed: {', '.join(MODES)}")
    h = _positive(graph.get("h", 1e-3), f"{where}.h", 1e-6, 1.0, "s")
    duration = _positive(duration if duration is not None else graph.get("duration", 30.0),
                         f"{where}.duration", h, 1e6, "s")
    analysis = graph.get("analysis") or {}
    if not isinstance(analysis, dict) or set(analysis) - {"skip_s"}:
        raise ScenarioError(f"{where}.analysis: allowed keys: skip_s")
    if "skip_s" in analysis:
        _positive(analysis["skip_s"], f"{where}.analysis.skip_s", 0.0, duration, "s")
    executables = graph.get("nodes") or {}
    sections = [k for k in doc if k != "graph"]
    unknown = [s for s in sections if s not in NODE_KINDS]
    if unknown:
        raise ScenarioError(f"{path}: unknown node section(s) {', '.join(unknown)}"
                            f"{did_you_mean(unknown, NODE_KINDS)}; known: {', '.join(NODE_KINDS)}")
    nodes = {name: _node_spec(name, doc[name], executables.get(name), graph, h, path) for name in sections}
    nodes = _remapped(nodes, graph.get("remap"), f"{where}.remap")
    _check_topology(nodes, path)
    allow = graph.get("allow_mismatch", False)
    if not isinstance(allow, bool):
        raise ScenarioError(f"{where}.allow_mismatch = {allow!r} is invalid; allowed: true or false")
    if not allow:
        _check_fit(nodes, path)
    companions = graph.get("companions") or {}
    if not isinstance(companions, dict) or set(companions) - set(nodes):
        raise ScenarioError(f"{where}.companions: a mapping from node sections ({', '.join(nodes)}) to "
                            "'package/executable'")
    process, own = _process_layout(graph.get("process", "composed"), nodes, f"{where}.process")
    return Scenario(name=path.stem, path=path, mode=mode, h=h, duration=duration, nodes=nodes,
                    description=str(graph.get("description", "")), analysis=analysis, process=process,
                    own_process=own,
                    companions={n: _executable(e, f"{where}.companions.{n}") for n, e in companions.items()})


def _process_layout(value, nodes, where) -> tuple[str, frozenset]:
    """``graph.process``: "composed", "per-node", or a mapping node -> "own" | "composed" (the rest composed)."""
    if value in PROCESS_LAYOUTS:
        return value, frozenset()
    if isinstance(value, dict) and set(value) <= set(nodes) and set(value.values()) <= {"own", "composed"}:
        return "composed", frozenset(n for n, v in value.items() if v == "own")
    raise ScenarioError(f"{where} = {value!r} is invalid; allowed: {' or '.join(PROCESS_LAYOUTS)}, or a mapping from "
                        f"node sections ({', '.join(nodes)}) to 'own' or 'composed'")


def _check_topology(nodes: dict[str, NodeSpec], path) -> None:
    """Exactly one pacer, and every input topic published by some node of the graph."""
    pacers = [n for n, spec in nodes.items() if spec.role == "pacer"]
    if len(pacers) != 1:
        kinds = [n for n, k in NODE_KINDS.items() if k.role == "pacer"]
        raise ScenarioError(f"{path}: a graph needs exactly one plant (pacer) section, one of {', '.join(kinds)}; "
                            f"found {len(pacers)}")
    published = {}
    for n, spec in nodes.items():
        for t in spec.outputs:
            if t in published:
                raise ScenarioError(f"{path}: nodes '{published[t]}' and '{n}' both publish {t}; allowed: one "
                                    "publisher per topic (graph.remap can rename one)")
            published[t] = n
    for name, spec in nodes.items():
        missing = [w for t, w in zip(spec.block_cls.INPUTS, spec.inputs)
                   if w not in published and t not in spec.block_cls.OPTIONAL]
        if missing:
            raise ScenarioError(f"{path}: node '{name}' ({spec.model}) needs {', '.join(missing)}, which no node "
                                "of the graph publishes; add the node section that provides it")


#: The commands of :meth:`mr_core.block.Block.command_kind` / :attr:`~mr_core.block.Block.ACCEPTS`, in words.
COMMANDS = {"none": "no command (passive)", "current": "an MR coil current", "force": "a force demand"}


def _check_fit(nodes: dict[str, NodeSpec], path) -> None:
    """Every commanded element (a damper) takes what the node commanding it (the controller) sends: an on/off law
    driving a viscous damper, or a fully active law the MR damper, is refused, naming the pair and what fits."""
    for name, spec in nodes.items():
        kind = spec.block_cls.command_kind(spec.params)
        if kind is None:
            continue
        for other, target in nodes.items():
            accepts = target.block_cls.accepts()
            if not accepts or kind in accepts or not set(target.inputs) & set(spec.outputs):
                continue
            models = [m for m, cls in target.kind.models.items() if kind in cls.accepts()]
            choice = next((s for s in spec.block_cls.PARAMS if s.name == "strategy"), None)
            setting = f"strategy '{spec.params.get('strategy', choice.default)}'" if choice else f"model '{spec.model}'"
            fits = [f"{other} model {' or '.join(models)}" if models else ""]
            if choice:
                strategies = [s for s in choice.choices if spec.block_cls.command_kind({"strategy": s}) in accepts]
                fits.append(f"{name} strategy {', '.join(strategies)}")
            raise ScenarioError(
                f"{path}: {name} {setting} commands {COMMANDS[kind]}, which {other} model '{target.model}' does not "
                f"take (it takes {' or '.join(COMMANDS[a] for a in accepts)}); what fits: "
                f"{'; or '.join(f for f in fits if f)}. Set graph.allow_mismatch: true to run this pair anyway")


def _remapped(nodes: dict[str, NodeSpec], remap, where) -> dict[str, NodeSpec]:
    """``graph.remap``: node section -> {block topic: graph topic}, as ROS remapping renames a node's topics (e.g. a
    controller reading ``estimator/body_velocity`` as its ``plant/body_velocity``)."""
    if remap is None:
        return nodes
    if not isinstance(remap, dict) or not all(isinstance(m, dict) for m in remap.values()):
        raise ScenarioError(f"{where} = {remap!r} is invalid; allowed: a mapping from node sections to "
                            "{block topic: graph topic}")
    unknown = [n for n in remap if n not in nodes]
    if unknown:
        raise ScenarioError(f"{where}: unknown node section(s) {', '.join(map(str, unknown))}"
                            f"{did_you_mean(list(map(str, unknown)), nodes)}; the graph's nodes: {', '.join(nodes)}")
    try:
        return {name: replace(spec, remap=check_remap(spec.block_cls, remap.get(name), f"{where}.{name}"))
                for name, spec in nodes.items()}
    except ParameterError as exc:
        raise ScenarioError(str(exc)) from None


def _executable(text, where) -> tuple[str, str]:
    package, _, exe = str(text).partition("/")
    if not package or not exe:
        raise ScenarioError(f"{where} = {text!r}; expected 'package/executable'")
    return package, exe


def _node_spec(name, section, executable, graph, h, path) -> NodeSpec:
    package, exe = _executable(executable, f"{path}: graph.nodes.{name}") if executable else (None, None)
    kind = ALTERNATIVES.get((name, f"{package}/{exe}"), NODE_KINDS[name])
    where = f"{path}: {name}"
    if not isinstance(section, dict) or set(section) != {"ros__parameters"}:
        raise ScenarioError(f"{where}: must be a mapping with one key 'ros__parameters'")
    params = dict(section["ros__parameters"] or {})
    model = params.pop("model", next(iter(kind.models)))
    if model not in kind.models:
        raise ScenarioError(f"{where}.model = {model!r} is invalid; allowed: {', '.join(kind.models)}")
    block_cls = kind.models[model]
    known = {s.name for s in block_cls.PARAMS}
    node_specs = {s.name: s for s in (*SCENARIO_NODE_PARAMS, *kind.node_params)}
    extra = {k: params.pop(k) for k in list(params) if k in node_specs}
    if "dt" in known:
        given = params.get("dt", h)
        if isinstance(given, bool) or not isinstance(given, (int, float)) or not math.isclose(given, h, rel_tol=1e-12):
            raise ScenarioError(f"{where}.dt = {given!r} is invalid; allowed: graph.h = {h} (or leave it out)")
        params["dt"] = h
    if "seed" in known and "seed" in graph and "seed" not in params:
        params["seed"] = graph["seed"]
    for spec in (*block_cls.PARAMS, *node_specs.values()):  # a file named in a scenario: relative to its directory
        for given in (params, extra):
            if spec.path and isinstance(given.get(spec.name), str) and given[spec.name]:
                file = pathlib.Path(given[spec.name]).expanduser()
                given[spec.name] = str(file if file.is_absolute() else pathlib.Path(path).resolve().parent / file)
    try:
        resolved = resolve_params(block_cls.PARAMS, params, f"{where} ({model})")
        extra = {k: node_specs[k].check(v, where) for k, v in extra.items()}
    except ParameterError as exc:
        raise ScenarioError(str(exc)) from None
    return NodeSpec(name=name, kind=kind, package=package or kind.package, executable=exe or kind.executable,
                    model=model,
                    params={**{k: v for k, v in resolved.items() if k in params}, **extra})


def _positive(value, where, lo, hi, unit) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = math.nan
    if not (math.isfinite(v) and lo <= v <= hi):
        raise ScenarioError(f"{where} = {value!r} is invalid; allowed: a number in [{lo}, {hi}] {unit}")
    return v
