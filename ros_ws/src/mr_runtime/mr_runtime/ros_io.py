"""Message classes, QoS and parameter descriptors for the contract topics (rclpy side)."""

from __future__ import annotations

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu
from std_msgs.msg import Float64

from mr_core import topics
from mr_core.block import ParamSpec

MSG_CLASSES = {topics.FLOAT64: Float64, topics.WRENCH: WrenchStamped, topics.IMU: Imu, topics.CLOCK: Clock,
               topics.DIAGNOSTICS: DiagnosticArray}
#: message types whose value goes with a std_msgs/Header (stamp and frame_id)
STAMPED = (WrenchStamped, Imu)


def msg_class(topic: str):
    """The rclpy message class of a contract topic."""
    return MSG_CLASSES[topics.msg_type(topic)]


def qos(mode: str) -> QoSProfile:
    """Publishers, and the recorder's subscriptions.  Lockstep: reliable keep-all (DESIGN 4).  Realtime:
    reliable, a bounded queue of one second at 1 kHz (deep enough that the recorder misses nothing while it
    is busy; a control-path subscriber keeps only its freshest sample, :func:`subscription_qos`)."""
    if mode == "lockstep":
        return QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def subscription_qos(mode: str) -> QoSProfile:
    """A block node's input subscriptions.  Lockstep: keep-all (the k-th message is step k).  Realtime: the
    freshest sample only, best effort (depth 1, no retransmission of a sample a newer one has replaced): a node
    that was held up never works through a queue of old commands.  (Reliable depth 1 was measured here to
    stall a cross-process command stream for 50 ms at a time, long enough to trip the damper's watchdog.)"""
    if mode == "lockstep":
        return qos(mode)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)


def latched_qos(depth: int = 1) -> QoSProfile:
    """Reliable, transient local: a late subscriber still gets the last ``depth`` samples (schedule, events)."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def to_value(msg) -> float:
    """The float a contract message carries (a Clock: its time in seconds; an Imu: linear_acceleration.z)."""
    if isinstance(msg, WrenchStamped):
        return msg.wrench.force.z
    if isinstance(msg, Imu):
        return msg.linear_acceleration.z
    if isinstance(msg, Clock):
        return msg.clock.sec + msg.clock.nanosec * 1e-9
    return msg.data


def source_ns(msg, lockstep: bool) -> int | None:
    """The wall time [ns] the source stamped a sample with, where the message says it: a realtime
    WrenchStamped's or Imu's header, a Clock's time; None otherwise (the receiver takes the arrival time)."""
    if isinstance(msg, Clock):
        return msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
    if isinstance(msg, STAMPED) and not lockstep:
        return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
    return None


def mark_imu(msg: Imu) -> Imu:
    """An Imu that carries linear acceleration only: orientation and angular velocity "not provided"
    (element 0 of their covariances -1, the sensor_msgs/Imu convention); linear_acceleration_covariance stays
    all 0, "unknown"."""
    msg.orientation_covariance[0] = -1.0
    msg.angular_velocity_covariance[0] = -1.0
    return msg


def fill_msg(msg, value: float, stamp_ns: int, frame_id: str):
    """Put ``value`` (and, with a header, the stamp and frame) into a reused message."""
    if isinstance(msg, STAMPED):
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        msg.header.frame_id = frame_id
        if isinstance(msg, WrenchStamped):
            msg.wrench.force.z = value
        else:
            mark_imu(msg).linear_acceleration.z = value
    else:
        msg.data = value
    return msg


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
    if cls is Imu:
        msg = mark_imu(Imu())
        msg.header.stamp = stamp(t)
        msg.header.frame_id = frame_id
        msg.linear_acceleration.z = value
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
