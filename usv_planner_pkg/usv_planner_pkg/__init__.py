"""Map / ECDIS loader and kinodynamic RRT*-smart planner nodes."""
