"""Pure core of every block: the block protocol, parameter specs, the topic contract, compiled kernels and the
command watchdog.  Imports no rclpy (docs/architecture.md)."""
