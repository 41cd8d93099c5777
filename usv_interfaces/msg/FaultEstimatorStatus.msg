# One input of the fault estimator (on /fault_estimator/status): a transition [t0, t1] of
# /usv/odom and /usv/thrust_cmd, or an input on which no decision was made and why.
std_msgs/Header header          # stamp: t1 (a refused input: its own stamp)
bool processed                  # false: no decision on this input; the estimate is held (reason)
string reason                   # why not processed; else "" or the decision's change
bool detecting                  # past the warm-up (before it the estimator only calibrates)
bool calibrating                # this transition was learned by the calibration (no fault suspected)
float64 residual_surge          # N, the calibrated residual of the nominal model
float64 residual_yaw            # N m
float64 noise_left              # N, the residual noise level sigma seen by each thruster
float64 noise_right             # N
ThrusterEstimate left
ThrusterEstimate right
FaultStatus estimate            # the current decision (header: t1; not rounded to the announcement grid)
