"""The Foxglove / Lichtblick layout (``mr_bringup/config/foxglove_layout.json``): one layout for live runs and bags.

Checked without ROS: the file is a classic exported layout ("Import layout from file"), its mosaic tree and
``configById`` agree, every message path names a contract topic (or ``/diagnostics``, ``/mrs/events``) and a
field chain that exists in that topic's ROS 2 message type (resolved against the rosbags Jazzy type store), and
the panels the run needs are there: body acceleration, tyre force, travel, damper force with its demand, current
command and the damper watchdog's state.
"""

from __future__ import annotations

import json
import pathlib
import re

import pytest
from rosbags.interfaces import Nodetype

from hils_bridge import models as hils_models
from mr_analysis.bags import TYPESTORE
from mr_core import topics
from mr_core.watchdog import CommandWatchdog
from mr_damper_model import models as damper_models

ROOT = pathlib.Path(__file__).resolve().parents[1]
#: The path the README points to.
LAYOUT_PATH = ROOT / "ros_ws" / "src" / "mr_bringup" / "config" / "foxglove_layout.json"

#: The panel types this layout may use, and the config keys that hold message paths or topics.
PANEL_TYPES = {"Plot", "StateTransitions", "RawMessages", "DiagnosticSummary", "DiagnosticStatusPanel", "Tab"}
#: Title keys: Foxglove's PANEL_TITLE_CONFIG_KEY and Lichtblick's.
TITLE_KEYS = ("foxglovePanelTitle", "lichtblickPanelTitle")
#: The topics a layout path may start with.
ALLOWED_TOPICS = {topics.absolute(name) for name in topics.TOPICS} | {topics.DIAGNOSTICS_TOPIC, topics.EVENTS_TOPIC}

NUMERIC = {"bool", "byte", "char", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64",
           "float32", "float64"}
#: Foxglove's State Transitions types (transitionableRosTypes; ROS 2 byte/char are uint8 there).
TRANSITIONABLE = (NUMERIC - {"float32", "float64"}) | {"string"}


# ----------------------------------------------------------------------------- message path resolver
class PathError(ValueError):
    """A message path that does not resolve (the message names the path and the reason)."""


_TOPIC = re.compile(r"(?:/[A-Za-z0-9_]+)+")
_VALUE = r"'[^']*'|\"[^\"]*\"|-?[0-9]+|true|false"
_FILTER = re.compile(r"\{(?P<path>[A-Za-z0-9_]+(?:\.[A-Za-z0-9_]+)*)(?P<op>==)(?P<value>" + _VALUE + r")\}")
_ELEMENT = re.compile(r"\.(?P<name>[A-Za-z0-9_]+)(?P<slice>\[(?:-?[0-9]+|-?[0-9]*:-?[0-9]*)\])?")


def split_topic(path: str) -> tuple[str, str]:
    """(topic, the rest) of a message path ``/topic.field...`` (Foxglove's grammar: slash-separated ids)."""
    m = _TOPIC.match(path)
    if not m:
        raise PathError(f"'{path}': no topic name at its start")
    return m.group(), path[m.end():]


def _fields(msgtype: str, path: str) -> dict:
    try:
        return dict(TYPESTORE.fielddefs[msgtype][1])
    except KeyError:
        raise PathError(f"'{path}': message type {msgtype} is not in the ROS 2 Jazzy type store") from None


def _field(msgtype: str, name: str, path: str) -> tuple:
    fields = _fields(msgtype, path)
    if name not in fields:
        raise PathError(f"'{path}': {msgtype} has no field '{name}' (fields: {', '.join(fields)})")
    return fields[name]


def _check_filter(msgtype: str | None, text: str, path: str) -> None:
    """A ``{a.b=='x'}`` filter: its field chain resolves in ``msgtype`` to a primitive the value can equal."""
    m = _FILTER.fullmatch(text)
    if not m:
        raise PathError(f"'{path}': filter {text} is not of the form {{field==value}} (the only operator Foxglove "
                        "supports)")
    if msgtype is None:
        raise PathError(f"'{path}': filter {text} applies to a primitive value")
    current: tuple = (Nodetype.NAME, msgtype)
    for name in m["path"].split("."):
        if current[0] != Nodetype.NAME:
            raise PathError(f"'{path}': filter {text}: '{name}' is not inside a message")
        current = _field(current[1], name, path)
    if current[0] != Nodetype.BASE:
        raise PathError(f"'{path}': filter {text} compares a non-primitive field")
    is_string = current[1][0] == "string"
    if is_string != (m["value"][0] in "'\""):
        raise PathError(f"'{path}': filter {text} compares a {current[1][0]} field with {m['value']}")


def resolve(path: str) -> tuple[str, str | None, bool]:
    """(topic, the primitive type the path ends in or None for a message or array, whether it yields one value).

    The field chain (``.wrench.force.z``, ``.status[:]{name=='/damper'}.values[:]{key=='k'}.value``, ``.level``)
    is checked against the topic's message definition: each name must be a field of the message it follows, an
    array field must be sliced (``[:]``, ``[N]``) before its elements' fields, only arrays may be sliced, and a
    filter's field must exist in the element it filters.  A ``[:]`` slice followed by a filter counts as one
    value (the filter picks it), an unfiltered ``[:]`` as many.
    """
    topic, rest = split_topic(path)
    if topic not in ALLOWED_TOPICS:
        raise PathError(f"'{path}': topic '{topic}' is not a contract topic (mr_core.topics), "
                        f"{topics.DIAGNOSTICS_TOPIC} or {topics.EVENTS_TOPIC}")
    msgtype: str | None = topics.msg_type(topic)
    base: str | None = None  # the primitive type once the chain reaches one
    single = True
    pos = 0
    if rest.startswith("{"):  # a filter on the message itself
        end = rest.index("}") + 1
        _check_filter(msgtype, rest[:end], path)
        pos = end
    while pos < len(rest):
        m = _ELEMENT.match(rest, pos)
        if not m:
            raise PathError(f"'{path}': cannot parse '{rest[pos:]}' (expected .field, [slice] or {{filter}})")
        pos = m.end()
        if msgtype is None:
            raise PathError(f"'{path}': '{m['name']}' follows a primitive ({base})" if base else
                            f"'{path}': '{m['name']}' follows an array without a slice ([:] or [N])")
        nodetype, desc = _field(msgtype, m["name"], path)
        if nodetype in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            if m["slice"] is None:
                msgtype, base = None, None  # the whole array: nothing may follow
                single = False
            else:
                (inner_type, inner), _ = desc
                msgtype, base = (inner, None) if inner_type == Nodetype.NAME else (None, inner[0])
                filtered = rest.startswith("{", pos)
                if ":" in m["slice"] and not filtered:
                    single = False
        elif m["slice"] is not None:
            raise PathError(f"'{path}': '{m['name']}' is not an array, it cannot be sliced with {m['slice']}")
        elif nodetype == Nodetype.NAME:
            msgtype, base = desc, None
        else:
            msgtype, base = None, desc[0]
        if rest.startswith("{", pos):
            end = rest.find("}", pos)
            if end < 0:
                raise PathError(f"'{path}': unterminated filter")
            _check_filter(msgtype, rest[pos:end + 1], path)
            pos = end + 1
    return topic, base, single


def resolve_value(path: str, types: set[str]) -> str:
    """Resolve a path that must give one primitive of ``types`` per message (a Plot or State Transitions series)."""
    _, base, single = resolve(path)
    if base is None:
        raise PathError(f"'{path}' ends in a message or an array, not a primitive field")
    if base not in types:
        raise PathError(f"'{path}' ends in a {base}; this panel needs one of {', '.join(sorted(types))}")
    if not single:
        raise PathError(f"'{path}' gives several values per message ([:] without a filter)")
    return base


def filters(path: str) -> dict[str, str]:
    """The filters of a path, field -> value (quotes stripped)."""
    return {m["path"]: m["value"].strip("'\"") for m in _FILTER.finditer(path)}


# ----------------------------------------------------------------------------- the layout
@pytest.fixture(scope="module")
def layout() -> dict:
    assert LAYOUT_PATH.is_file(), f"the README's layout file {LAYOUT_PATH.relative_to(ROOT)} is missing"
    return json.loads(LAYOUT_PATH.read_text(encoding="utf-8"))


def panel_type(panel_id: str) -> str:
    return panel_id.split("!")[0]


def leaves(node, configs: dict, where: str = "layout") -> list[str]:
    """The panel ids of a mosaic tree, in Tab panels' tabs too; checks the tree's shape on the way."""
    if isinstance(node, str):
        found = [node]
        if panel_type(node) == "Tab":
            tab = configs.get(node, {})
            assert isinstance(tab.get("tabs"), list) and isinstance(tab.get("activeTabIdx"), int), \
                f"{node}: a Tab panel's config needs 'activeTabIdx' and 'tabs'"
            for i, t in enumerate(tab["tabs"]):
                assert isinstance(t.get("title"), str), f"{node} tab {i}: no title"
                if t.get("layout") is not None:
                    found += leaves(t["layout"], configs, f"{node} tab {i}")
        return found
    assert isinstance(node, dict), f"{where}: a mosaic node is a panel id or a split, not {node!r}"
    assert {"first", "second", "direction"} <= node.keys() <= {"first", "second", "direction", "splitPercentage"}, \
        f"{where}: a split has first, second, direction (and splitPercentage), not {sorted(node)}"
    assert node["direction"] in ("row", "column"), f"{where}: direction {node['direction']!r}"
    pct = node.get("splitPercentage", 50)
    assert isinstance(pct, int | float) and 0 < pct < 100, f"{where}: splitPercentage {pct!r}"
    return leaves(node["first"], configs, where + ".first") + leaves(node["second"], configs, where + ".second")


def message_paths(configs: dict) -> list[tuple[str, str, str]]:
    """(panel id, kind, path) of every message path and topic in the panels' configs; kind: "plot", "state",
    "raw" or "topic"."""
    found = []
    for pid, cfg in configs.items():
        kind = panel_type(pid)
        if kind == "Plot":
            found += [(pid, "plot", p["value"]) for p in cfg["paths"]]
            if cfg.get("xAxisPath"):
                found.append((pid, "plot", cfg["xAxisPath"]["value"]))
        elif kind == "StateTransitions":
            found += [(pid, "state", p["value"]) for p in cfg["paths"]]
        elif kind == "RawMessages":
            found += [(pid, "raw", cfg[k]) for k in ("topicPath", "diffTopicPath") if cfg.get(k)]
        elif kind in ("DiagnosticSummary", "DiagnosticStatusPanel"):
            found.append((pid, "topic", cfg["topicToRender"]))
    return found


def panels(configs: dict, kind: str) -> dict:
    return {pid: cfg for pid, cfg in configs.items() if panel_type(pid) == kind}


def plotted(cfg: dict) -> set[str]:
    return {p["value"] for p in cfg["paths"] if p.get("enabled", True)}


def test_layout_file_is_where_the_readme_says():
    assert LAYOUT_PATH.is_file(), f"{LAYOUT_PATH.relative_to(ROOT)} is missing"


def test_classic_exported_layout(layout):
    """The keys and types Lichtblick's validateLayoutData and Foxglove's import expect."""
    assert set(layout) == {"configById", "layout", "globalVariables", "userNodes", "playbackConfig"}
    assert isinstance(layout["configById"], dict) and layout["configById"]
    assert layout["globalVariables"] == {} and layout["userNodes"] == {}
    assert isinstance(layout["playbackConfig"].get("speed"), int | float)
    assert isinstance(layout["layout"], str | dict)


def test_mosaic_leaves_are_the_configured_panels(layout):
    configs = layout["configById"]
    ids = leaves(layout["layout"], configs)
    repeated = sorted({i for i in ids if ids.count(i) > 1})
    assert not repeated, f"panels placed more than once: {repeated}"
    assert set(ids) == set(configs), (f"in the layout but not configured: {sorted(set(ids) - set(configs))}; "
                                      f"configured but not placed: {sorted(set(configs) - set(ids))}")
    for pid in configs:
        assert re.fullmatch(r"[A-Za-z0-9]+![A-Za-z0-9_-]+", pid), f"panel id {pid!r} is not Type!id"
        assert panel_type(pid) in PANEL_TYPES, f"{pid}: panel type {panel_type(pid)} is not one this test checks"


def test_panels_have_titles_and_plots_are_time_synced(layout):
    for pid, cfg in layout["configById"].items():
        if panel_type(pid) == "Tab":
            continue
        titles = {cfg.get(k) for k in TITLE_KEYS}
        assert len(titles) == 1 and isinstance(cfg.get(TITLE_KEYS[0]), str) and cfg[TITLE_KEYS[0]], \
            f"{pid}: needs the same non-empty title in {' and '.join(TITLE_KEYS)}"
    for pid, cfg in panels(layout["configById"], "Plot").items():
        assert cfg["xAxisVal"] == "timestamp" and cfg["isSynced"] is True, f"{pid}: not plotted against synced time"
        for key in ("showXAxisLabels", "showYAxisLabels", "showLegend", "legendDisplay", "showPlotValuesInLegend",
                    "sidebarDimension"):
            assert key in cfg, f"{pid}: no '{key}'"
        for p in cfg["paths"]:
            assert p.keys() >= {"value", "enabled", "timestampMethod", "label"}, f"{pid}: path {p}"
            assert p["timestampMethod"] == "receiveTime", f"{pid}: {p['value']} not on receive (log) time"
            unit = topics.TOPICS.get(split_topic(p["value"])[0].lstrip("/"), (None, "?"))[1]
            assert f"[{unit}]" in cfg[TITLE_KEYS[0]], f"{pid}: title {cfg[TITLE_KEYS[0]]!r} lacks the unit [{unit}]"
    for pid, cfg in panels(layout["configById"], "StateTransitions").items():
        assert cfg["isSynced"] is True, f"{pid}: not synced"
        for p in cfg["paths"]:
            assert p.keys() >= {"value", "timestampMethod"}, f"{pid}: path {p}"


def test_every_message_path_resolves(layout):
    """Each path's topic is a contract topic (or /diagnostics, /mrs/events) and its fields exist in its type."""
    errors = []
    for pid, kind, path in message_paths(layout["configById"]):
        try:
            if kind == "plot":
                resolve_value(path, NUMERIC)
            elif kind == "state":
                resolve_value(path, TRANSITIONABLE)
            elif kind == "raw":
                resolve(path)
            else:
                topic, rest = split_topic(path)
                assert not rest, f"'{path}': topicToRender is a topic, not a path"
                if topic != topics.DIAGNOSTICS_TOPIC and topics.msg_type(topic) != topics.DIAGNOSTICS:
                    raise PathError(f"'{path}': a diagnostics panel needs a DiagnosticArray topic")
        except PathError as e:
            errors.append(f"{pid}: {e}")
    assert not errors, "message paths that do not resolve:\n" + "\n".join(errors)
    assert message_paths(layout["configById"]), "no message paths found"


def test_required_panels(layout):
    configs = layout["configById"]
    plots = panels(configs, "Plot")
    everything = set().union(*(plotted(c) for c in plots.values()))
    for path in ("/plant/body_acceleration.data", "/plant/tyre_force.wrench.force.z",
                 "/plant/suspension_travel.data", "/damper/current_cmd.data"):
        assert path in everything, f"no Plot shows {path}"
    force = {"/damper/force.wrench.force.z", "/damper/force_demand.wrench.force.z"}
    assert any(force <= plotted(c) for c in plots.values()), "no Plot shows damper force and demand together"


def test_watchdog_state_panel(layout):
    """A State Transitions series of the damper's failsafe_active (its /diagnostics status, name /damper)."""
    configs = layout["configById"]
    watchdog_keys = CommandWatchdog("damper/current_cmd", 0.05, 0.0).diagnostics()
    series = [p["value"] for c in panels(configs, "StateTransitions").values() for p in c["paths"]]
    failsafe = [s for s in series if split_topic(s)[0] == topics.DIAGNOSTICS_TOPIC
                and filters(s) == {"name": "/damper", "key": "failsafe_active"} and s.endswith(".value")]
    assert failsafe, f"no State Transitions series of /damper's failsafe_active; series: {series}"
    for s in series:
        for key in re.findall(r"\{key==['\"]([^'\"]*)['\"]\}", s):
            assert key in watchdog_keys, f"'{s}': the watchdog reports no key '{key}' ({', '.join(watchdog_keys)})"

    summaries = panels(configs, "DiagnosticSummary")
    assert [c["topicToRender"] for c in summaries.values()] == [topics.DIAGNOSTICS_TOPIC]
    details = list(panels(configs, "DiagnosticStatusPanel").values())
    assert len(details) == 1 and details[0]["topicToRender"] == topics.DIAGNOSTICS_TOPIC
    assert details[0]["selectedName"] == "/damper"
    # The panel looks statuses up by hardware_id (the block's NAME): the default damper model's.
    default_model = next(iter(damper_models.MODELS["damper"].values()))
    assert details[0]["selectedHardwareId"] == default_model.NAME
    names = {cls.NAME for m in (damper_models, hils_models) for cls in m.MODELS["damper"].values()}
    assert details[0]["selectedHardwareId"] in names


# ----------------------------------------------------------------------------- the resolver itself
@pytest.mark.parametrize("path, base", [
    ("/plant/body_acceleration.data", "float64"),
    ("/damper/force_demand.wrench.force.z", "float64"),
    ("/diagnostics.status[:]{name=='/damper'}.values[:]{key=='failsafe_active'}.value", "string"),
    ('/diagnostics.status[:]{name=="/damper"}.level', "byte"),
    ("/mrs/events.status[0].hardware_id", "string"),
    ("/plant/tyre_force.header.stamp.sec", "int32"),
])
def test_resolver_accepts(path, base):
    assert resolve_value(path, NUMERIC | {"string"}) == base


@pytest.mark.parametrize("path, reason", [
    ("/plant/tyre_force.wrench.force.w", "no field 'w'"),
    ("/plant/body_acceleration.value", "no field 'value'"),
    ("/damper/force.data", "no field 'data'"),
    ("/damper/forces.wrench.force.z", "not a contract topic"),
    ("/diagnostics.status.name", "array without a slice"),
    ("/diagnostics.status[:].name", "several values"),
    ("/diagnostics.status[:]{nam=='/damper'}.level", "no field 'nam'"),
    ("/diagnostics.status[:]{name==3}.level", "compares a string field"),
    ("/diagnostics.status[:]{name!='/damper'}.level", "only operator"),
    ("/plant/tyre_force.wrench[0].force.z", "cannot be sliced"),
    ("/plant/tyre_force.wrench.force", "not a primitive"),
    ("/plant/tyre_force.wrench.force.z.x", "follows a primitive"),
    ("/plant/tyre_force.wrench..force", "cannot parse"),
    ("plant/body_acceleration.data", "no topic name"),
])
def test_resolver_rejects(path, reason):
    with pytest.raises(PathError, match=re.escape(reason)) as info:
        resolve_value(path, NUMERIC | {"string"})
    assert path in str(info.value)  # the message names the bad path
