"""Path-tracking control (SPEC §4-6): nominal model, RBF network, MPC, fault-tolerant strategy,
reference generation and the controller that combines them (no rclpy)."""
