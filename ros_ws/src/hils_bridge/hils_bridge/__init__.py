"""HILS bridge: swap the simulated damper for real actuator I/O (thesis ch. 6)."""
