"""RBF-MPC path-tracking controller with the fault-tolerant strategy, and the traditional MPC baseline."""
