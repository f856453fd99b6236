"""The simulation core below the ROS layer: the offline engine, its compiled loop and streaming metrics.

It takes blocks and their wiring (:class:`mr_sim.graph.Graph`) and imports neither rclpy nor the model
packages, so any package may run blocks offline (docs/architecture.md)."""
