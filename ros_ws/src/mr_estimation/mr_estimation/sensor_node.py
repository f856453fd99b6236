"""Sensor node: the true body acceleration and suspension travel in, what the car's sensors give out.

``sensors/body_imu`` (sensor_msgs/Imu: the accelerometer's specific force a + g in ``linear_acceleration.z``,
orientation and angular velocity "not provided", REP 145) and ``sensors/suspension_travel`` (std_msgs/Float64),
with the noise, bias, drift, bandwidth, range and resolution of :class:`mr_estimation.sensors.SensorSuite`,
and its injectable faults (``accel_fault``: stuck, saturated, dropout)::

    ros2 run mr_estimation sensor_node --ros-args -p accel_fault:=stuck -p accel_fault_at:=5.0
"""

from mr_estimation import models
from mr_runtime.host import run
from mr_runtime.node_runtime import BlockNode


class SensorNode(BlockNode):
    MODELS = models.MODELS["sensors"]


def main(args=None):
    raise SystemExit(run(SensorNode, "sensors", args))
