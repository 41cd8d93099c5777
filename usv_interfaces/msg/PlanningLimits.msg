# Bounds of the planning model (SPEC §2) a trajectory was planned with: the vessel's healthy
# planning limits (vessel.yaml), or those of a degraded vessel derived from its thruster faults.
float64 v_max          # m/s, 0 <= v <= v_max
float64 a_min          # m/s^2 (< 0)
float64 a_max          # m/s^2 (> 0)
float64 w_min          # rad/s (< 0): bound of right (clockwise) turns
float64 w_max          # rad/s (> 0): bound of left (counter-clockwise) turns
float64 alpha_min      # rad/s^2 (< 0)
float64 alpha_max      # rad/s^2 (> 0)
float64 cruise_speed   # m/s, the speed the planner steers at
