# One control step of the MPC (published on /controller/status).
uint8 FALLBACK_NONE=0      # the optimiser's solution was applied
uint8 FALLBACK_SHIFTED=1   # solver failed: the shifted previous solution was applied
uint8 FALLBACK_ZERO=2      # no usable solution / bad input: zero thrust was applied

std_msgs/Header header
string mode                 # traditional | rbf | rbf_ftc
bool ok                     # false when a fallback or an error decided the command
string message              # human-readable reason when not ok (empty otherwise)
float64 solve_time          # s, wall-clock time of the optimisation
float64 cost                # objective value of the applied solution
float64 cross_track_error   # m, signed, positive = vessel left of the path
float64 heading_error       # rad, vessel yaw minus path tangent, wrapped to [-pi, pi)
float64 nn_residual         # RMS one-step velocity prediction error of the learned model (m/s, rad/s)
string solver_status        # the solver's own return status
uint8 fallback              # FALLBACK_* above
float64 progress            # m, arc length of the projection onto the reference path
bool goal_reached           # true once the vessel is within the goal radius of the path end
float64 commanded_left      # N, the command sent (equals /usv/thrust_cmd)
float64 commanded_right     # N
float64 lag                 # m, reference.tracking = time: arc length where the plan is now minus progress (> 0: behind the plan's clock); 0 with path following
