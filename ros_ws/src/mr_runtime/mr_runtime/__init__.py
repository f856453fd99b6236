"""The node layer: the rclpy shell of every block node (lockstep and realtime), its process host, the
intra-process bus, the schedules and message I/O (docs/architecture.md)."""
