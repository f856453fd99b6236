"""The topic contract (DESIGN 3): names, message types and units.

SI units (REP 103), heave up positive.  ``v_rel`` = body velocity - wheel (or base) velocity is
the damper's extension rate; damper force F > 0 resists extension, so F * v_rel > 0 is
dissipation, and F acts on the body as -F and on the wheel/base as +F.

Every data topic carries one float per exchange step: std_msgs/Float64 ``data``,
geometry_msgs/WrenchStamped ``wrench.force.z`` or sensor_msgs/Imu ``linear_acceleration.z`` (the
accelerometer's specific force, REP 145; orientation and angular velocity not provided).  This module
holds names and type *strings* only, so pure code (engine, analysis) can use it without rclpy.
"""

FLOAT64 = "std_msgs/msg/Float64"
WRENCH = "geometry_msgs/msg/WrenchStamped"
CLOCK = "rosgraph_msgs/msg/Clock"
DIAGNOSTICS = "diagnostic_msgs/msg/DiagnosticArray"
IMU = "sensor_msgs/msg/Imu"

#: topic -> (message type, unit, description)
TOPICS = {
    "road/displacement": (FLOAT64, "m", "road surface (or base) displacement"),
    "road/velocity": (FLOAT64, "m/s", "road surface (or base) velocity"),
    "plant/body_velocity": (FLOAT64, "m/s", "body (sprung or isolated mass) velocity"),
    "plant/wheel_velocity": (FLOAT64, "m/s", "wheel velocity (base velocity for the SDOF isolator)"),
    "damper/displacement": (FLOAT64, "m", "damper extension from static equilibrium"),
    "damper/velocity": (FLOAT64, "m/s", "damper extension rate v_rel"),
    "damper/current_cmd": (FLOAT64, "A", "MR damper coil current command"),
    "damper/force": (WRENCH, "N", "damper force (force.z), > 0 resists extension"),
    "damper/force_demand": (WRENCH, "N", "controller force demand (force.z)"),
    "plant/body_acceleration": (FLOAT64, "m/s^2", "body acceleration"),
    "plant/suspension_travel": (FLOAT64, "m", "suspension working space (body - wheel displacement)"),
    "plant/tyre_force": (WRENCH, "N", "dynamic tyre contact force (force.z), compression positive"),
    "landing/strut_displacement": (FLOAT64, "m", "shock strut stroke, compression positive"),
    "landing/strut_velocity": (FLOAT64, "m/s", "shock strut stroke rate, compression positive"),
    "landing/strut_force": (WRENCH, "N", "shock strut force (force.z), compression positive"),
    "landing/yield_stress_cmd": (FLOAT64, "Pa", "MR fluid yield stress command"),
    "landing/current_cmd": (FLOAT64, "A", "MR valve coil current command (strut test machine, Ch. 4)"),
    "landing/pressure_fluid": (FLOAT64, "Pa", "strut fluid pressure P_2, the non-gas side of the piston (absolute)"),
    "landing/pressure_gas": (FLOAT64, "Pa", "strut gas pressure P_1 = P_a, the gas side (absolute)"),
    "landing/tyre_force": (FLOAT64, "N", "tyre force (drop test, Eq. 3-11)"),
    "landing/tyre_deflection": (FLOAT64, "m", "tyre deflection"),
    "landing/upper_displacement": (FLOAT64, "m", "upper (aircraft) mass displacement, downwards positive"),
    "landing/upper_velocity": (FLOAT64, "m/s", "upper mass velocity, downwards positive"),
    "landing/upper_acceleration": (FLOAT64, "m/s^2", "upper mass acceleration, downwards positive"),
    "landing/tyre_contact": (FLOAT64, "", "1 while the tyre is on the ground, 0 after lift-off"),
    # what a car measures (mr_estimation's sensor node) and what its ECU estimates from it (state_estimator)
    "sensors/body_imu": (IMU, "m/s^2", "body accelerometer: specific force a + g in linear_acceleration.z (REP 145)"),
    "sensors/suspension_travel": (FLOAT64, "m", "measured suspension travel (body - wheel displacement)"),
    "estimator/body_velocity": (FLOAT64, "m/s", "estimated body velocity"),
    "estimator/wheel_velocity": (FLOAT64, "m/s", "estimated wheel velocity"),
    "estimator/damper_velocity": (FLOAT64, "m/s", "estimated damper extension rate v_rel"),
    "estimator/sensor_fault": (FLOAT64, "", "sensor plausibility: 0 plausible, else the fault's code, "
                               "SENSOR_FAULTS.index(name), latched"),
}

#: The codes of ``estimator/sensor_fault``: the index of the fault's name (0: the sensors are plausible).
SENSOR_FAULTS = ("none", "stuck", "saturated", "dropout")

CLOCK_TOPIC = "/clock"
DIAGNOSTICS_TOPIC = "/diagnostics"
#: run events of every node (stale inputs, fail-safe, recovery): diagnostic_msgs/DiagnosticArray, one
#: status per event (name: node, hardware_id: kind, message: text), reliable, transient local
EVENTS_TOPIC = "/mrs/events"
#: the realtime schedule's t0 (rosgraph_msgs/Clock, wall clock), published by the pacer, transient local
SCHEDULE_TOPIC = "/mrs/schedule"


def msg_type(topic: str) -> str:
    """The message type string of a contract topic (with or without a leading slash)."""
    name = topic.lstrip("/")
    if topic in (CLOCK_TOPIC, SCHEDULE_TOPIC):
        return CLOCK
    if topic in (DIAGNOSTICS_TOPIC, EVENTS_TOPIC):
        return DIAGNOSTICS
    try:
        return TOPICS[name][0]
    except KeyError:
        raise KeyError(f"'{topic}' is not a contract topic; known: {', '.join(sorted(TOPICS))}") from None


def absolute(topic: str) -> str:
    """The fully qualified name used in bags and on the graph."""
    return topic if topic.startswith("/") else "/" + topic
