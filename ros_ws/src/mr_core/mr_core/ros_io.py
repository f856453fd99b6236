"""Message classes, QoS and parameter descriptors for the contract topics (rclpy side)."""

from __future__ import annotations

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

from mr_core import topics
from mr_core.block import ParamSpec

MSG_CLASSES = {topics.FLOAT64: Float64, topics.WRENCH: WrenchStamped, topics.CLOCK: Clock,
               topics.DIAGNOSTICS: DiagnosticArray}


def msg_class(topic: str):
    """The rclpy message class of a contract topic."""
    return MSG_CLASSES[topics.msg_type(topic)]


def qos(mode: str) -> QoSProfile:
    """Lockstep: reliable keep-all (DESIGN 4).  Realtime: reliable, a bounded queue of one second at 1 kHz
    (deep enough that a subscriber's scheduling hiccup, e.g. the recorder writing a chunk, drops nothing)."""
    if mode == "lockstep":
        return QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def to_value(msg) -> float:
    """The float a contract message carries."""
    if isinstance(msg, WrenchStamped):
        return msg.wrench.force.z
    return msg.data


def stamp(t: float):
    """builtin_interfaces/Time of ``t`` seconds (exact integer nanoseconds)."""
    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def to_msg(topic: str, value: float, t: float, frame_id: str):
    """A contract message carrying ``value`` (stamped with ``t`` where the type has a header)."""
    cls = msg_class(topic)
    if cls is WrenchStamped:
        msg = WrenchStamped()
        msg.header.stamp = stamp(t)
        msg.header.frame_id = frame_id
        msg.wrench.force.z = value
        return msg
    return Float64(data=value)


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """A ROS parameter descriptor with the spec's description, unit and range."""
    text = spec.description + (f" [{spec.unit}]" if spec.unit else "")
    d = ParameterDescriptor(name=spec.name, description=text, read_only=not spec.runtime,
                            additional_constraints=f"allowed: {spec.allowed()}")
    if spec.kind == "float" and spec.lo is not None and spec.hi is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(spec.lo), to_value=float(spec.hi))]
    elif spec.kind == "int" and spec.lo is not None and spec.hi is not None:
        d.integer_range = [IntegerRange(from_value=int(spec.lo), to_value=int(spec.hi), step=1)]
    return d


def ros_default(spec: ParamSpec):
    """The default in the ROS parameter type of the spec."""
    if spec.kind == "float":
        return float(spec.default)
    if spec.kind == "int":
        return int(spec.default)
    return spec.default
