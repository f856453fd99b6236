"""Numeric signals of any rosbag2 bag, and one time base for all of them.

:func:`read_signals` reads chosen topics of a bag written by anything that writes rosbag2 (this
project's recorder and ``mrs sim``, ``ros2 bag record``, MCAP or sqlite3 storage), through ``rosbags``:
``std_msgs/msg/Float64`` gives ``data``, ``geometry_msgs/msg/WrenchStamped`` gives ``wrench.force.z``,
``sensor_msgs/msg/Imu`` gives ``linear_acceleration.z`` (the contract topics, DESIGN 3).  Only the requested
topics are decoded; every other connection (``/rosout``, ``/parameter_events``, ``/tf``, ``/events/write_split``
of a ``ros2 bag record -a``) is skipped without deserialising a message of it.

Times are the bag's *log* times, in seconds from the start of the recording (the earliest start time of the
bags read; ns precision, which seconds since the epoch in a float64 would lose): the receive time of
``ros2 bag record``, sim time ``k h`` in a lockstep bag of this project, wall time in a realtime one.  Not
the header stamps of stamped messages: the log time is the one clock that every topic of a bag shares
(Float64 has no header, and a sim-time graph recorded without ``--use-sim-time`` stamps its headers in sim
time but logs wall time), so mixing the two would offset the topics against each other.

A recorder receives each topic on its own, so the topics of a ``ros2 bag record`` bag have independent,
jittered times; :func:`on_time_base` puts them on one time base by linear interpolation, trimmed to the
span that every topic covers.
"""

from __future__ import annotations

import pathlib
from collections.abc import Iterable, Mapping
from operator import attrgetter
from typing import NamedTuple

import numpy as np
from rosbags.rosbag2 import Reader
from scipy import signal as sps

from mr_analysis.bags import TYPESTORE
from mr_core import topics as contract

#: message type -> the field holding the float it carries
FIELDS = {contract.FLOAT64: "data", contract.WRENCH: "wrench.force.z", contract.IMU: "linear_acceleration.z"}
DECODERS = {typ: attrgetter(field) for typ, field in FIELDS.items()}


class Signal(NamedTuple):
    """One topic's samples: log times ``t`` (s from the recording's start, increasing) and ``values`` (the topic's
    unit)."""

    t: np.ndarray
    values: np.ndarray


class MissingTopicsError(ValueError):
    """A bag without (or with no message on) topics that were asked for."""

    def __init__(self, bag: str, missing: Iterable[str], available: Mapping[str, str]) -> None:
        self.bag, self.missing, self.available = bag, tuple(missing), dict(available)
        has = ", ".join(f"{t} ({typ})" for t, typ in sorted(self.available.items())) or "no topic"
        super().__init__(f"bag '{bag}' has no message on {', '.join(self.missing)}; it has {has}")


class UnsupportedTopicError(ValueError):
    """A requested topic whose message type carries no number this module reads."""


def _name(topic: str) -> str:
    return topic.lstrip("/")


def read_signals(bags: str | pathlib.Path | Iterable[str | pathlib.Path], topics: Iterable[str]) -> dict[str, Signal]:
    """``{topic: Signal(t, values)}`` of ``topics`` (keys without the leading slash; given with or without).

    ``bags`` is one bag directory or several, the parts of one recording (e.g. one bag per machine):
    their messages are merged in time order.  Raises :class:`MissingTopicsError` naming the bag, the missing
    topics and the topics the bag has, :class:`UnsupportedTopicError` for a topic of another message type,
    ``FileNotFoundError`` for a directory that is not a bag.
    """
    paths = [pathlib.Path(bags)] if isinstance(bags, (str, pathlib.Path)) else [pathlib.Path(b) for b in bags]
    wanted = list(dict.fromkeys(_name(t) for t in topics))
    if not paths or not wanted:
        raise ValueError("read_signals needs at least one bag and one topic")
    parts: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {t: [] for t in wanted}
    starts = []
    for path in paths:
        start_ns, signals = _read_one(path, wanted)
        starts.append(start_ns)
        for topic, signal in signals.items():
            parts[topic].append(signal)
    t0 = min(starts)
    out = {}
    for topic, chunks in parts.items():
        t_ns = np.concatenate([c[0] for c in chunks])
        v = np.concatenate([c[1] for c in chunks])
        order = np.argsort(t_ns, kind="stable")
        out[topic] = Signal((t_ns[order] - t0) * 1e-9, v[order])
    return out


def _read_one(path: pathlib.Path, wanted: list[str]) -> tuple[int, dict[str, tuple[np.ndarray, np.ndarray]]]:
    """The bag's start (ns) and ``{topic: (log times in ns, values)}``."""
    if not (path / "metadata.yaml").is_file():
        raise FileNotFoundError(f"'{path}' is not a rosbag2 bag (no metadata.yaml)")
    with Reader(path) as reader:
        available = {c.topic: c.msgtype for c in reader.connections}
        counts: dict[str, int] = {}
        for c in reader.connections:
            counts[_name(c.topic)] = counts.get(_name(c.topic), 0) + c.msgcount
        missing = [t for t in wanted if not counts.get(t)]
        if missing:
            raise MissingTopicsError(str(path), missing, available)
        conns = [c for c in reader.connections if _name(c.topic) in wanted]
        for c in conns:
            if c.msgtype not in DECODERS:
                raise UnsupportedTopicError(f"bag '{path}': topic {c.topic} is {c.msgtype}; readable types: "
                                            + ", ".join(f"{typ} ({field})" for typ, field in FIELDS.items()))
        data: dict[str, tuple[list, list]] = {t: ([], []) for t in wanted}
        for conn, t_ns, raw in reader.messages(connections=conns):
            ts, vs = data[_name(conn.topic)]
            ts.append(t_ns)
            vs.append(DECODERS[conn.msgtype](TYPESTORE.deserialize_cdr(raw, conn.msgtype)))
        start = reader.start_time
    return start, {t: (np.asarray(ts, dtype=np.int64), np.asarray(vs, dtype=float)) for t, (ts, vs) in data.items()}


def common_span(signals: Mapping[str, Signal]) -> tuple[float, float]:
    """``(t_first, t_last)``: the time span (s) that every signal covers; ``ValueError`` if they do not overlap."""
    t0 = max(float(s.t[0]) for s in signals.values())
    t1 = min(float(s.t[-1]) for s in signals.values())
    if not t1 > t0:
        spans = ", ".join(f"{k}: {s.t[0]:.6f}-{s.t[-1]:.6f} s" for k, s in signals.items())
        raise ValueError(f"the signals share no time span ({spans})")
    return t0, t1


def median_step(t: np.ndarray) -> float:
    """The median sampling interval of the times ``t`` (s): the step of a jittered but regular record."""
    if len(t) < 2:
        raise ValueError("a signal of fewer than two samples has no sampling interval")
    return float(np.median(np.diff(t)))


def uniform_times(signals: Mapping[str, Signal], h: float) -> np.ndarray:
    """The uniform times ``t_first + k h`` (s) within :func:`common_span`."""
    t0, t1 = common_span(signals)
    if not h > 0.0:
        raise ValueError(f"step h = {h!r} s must be > 0")
    return t0 + h * np.arange(int(np.floor((t1 - t0) / h + 1e-6)) + 1)   # 1e-6 step: times logged to the ns


def on_time_base(signals: Mapping[str, Signal], t_ref: str | np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Every signal linearly interpolated onto ``t_ref`` (a topic of ``signals``, whose times are taken, or an
    array of times, s), trimmed to the :func:`common_span`: returns ``(t, {topic: values})``.

    Linear interpolation between a topic's own samples: a sample's value is taken to hold at its log time.
    """
    if isinstance(t_ref, str):
        if _name(t_ref) not in signals:
            raise ValueError(f"reference topic {t_ref!r} is not among the signals ({', '.join(signals)})")
        t_ref = signals[_name(t_ref)].t
    t0, t1 = common_span(signals)
    t = np.asarray(t_ref, dtype=float)
    t = t[(t >= t0 - 1e-9) & (t <= t1 + 1e-9)]      # 1 ns: the resolution of the log times
    return t, {k: np.interp(t, s.t, s.values) for k, s in signals.items()}


def zero_phase_lowpass(x: np.ndarray, h: float, cutoff_hz: float, order: int = 4) -> np.ndarray:
    """``x`` (sampled every ``h`` s) through a Butterworth low-pass of ``order`` at ``cutoff_hz`` forwards and
    backwards (``filtfilt``): no phase lag, magnitude ``1 / (1 + (f / f_c)^(2 order))``."""
    nyquist = 0.5 / h
    if not 0.0 < cutoff_hz < nyquist:
        raise ValueError(f"low-pass cut-off {cutoff_hz!r} Hz is invalid; allowed: (0, {nyquist:g}) Hz, below the "
                         f"Nyquist frequency of the {h:g} s step")
    b, a = sps.butter(order, cutoff_hz / nyquist)
    return sps.filtfilt(b, a, np.asarray(x, dtype=float))


#: How :func:`aligned` puts topics on one time base.
ALIGNMENTS = ("auto", "index", "time")


def aligned(signals: Mapping[str, Signal], reference: str, align: str = "auto", h: float | None = None,
            bag: str = "") -> tuple[float, str, dict[str, np.ndarray]]:
    """``(h, alignment, {topic: values})``: the signals as samples of one record of step ``h``.

    ``"index"`` takes the k-th message of every topic as sample k (in a lockstep graph the k-th message on a
    topic belongs to step k, DESIGN 4), ``"time"`` interpolates every topic onto a uniform grid of step ``h`` over
    their common span (:func:`on_time_base`); ``"auto"`` is ``index`` when every topic holds the same number of
    messages (a recording that lost none) and ``time`` otherwise.  ``h`` defaults to the ``reference`` topic's
    :func:`record_step`.
    """
    if align not in ALIGNMENTS:
        raise ValueError(f"align = {align!r} is invalid; allowed: {', '.join(ALIGNMENTS)}")
    counts = {len(s.t) for s in signals.values()}
    alignment = ("index" if len(counts) == 1 else "time") if align == "auto" else align
    step = h if h is not None else record_step(signals[_name(reference)].t, alignment == "index")
    if not step > 0.0:
        raise ValueError(f"bag '{bag}': step h = {step!r} s must be > 0 (give h)")
    if alignment == "index":
        n = min(counts)
        return step, alignment, {t: s.values[:n] for t, s in signals.items()}
    return step, alignment, on_time_base(signals, uniform_times(signals, step))[1]


def record_step(t: np.ndarray, lossless: bool) -> float:
    """The sample step h of a record with log times ``t`` (s): the least-squares slope of ``t`` against the sample
    number, so that the receive jitter averages out over the record (the median interval is biased by it, by
    0.1 % with the jitter of tests/mrs_testing/ros2_record.py).  Message i is sample i of a ``lossless`` record;
    otherwise each interval counts ``round(dt / median interval)`` samples, so a lost message counts."""
    if lossless:
        k = np.arange(len(t), dtype=float)
    else:
        k = np.concatenate([[0.0], np.cumsum(np.maximum(np.rint(np.diff(t) / median_step(t)), 1.0))])
    return float(np.polyfit(k, t, 1)[0])
