# A change of the tracked reference announced ahead (mission_manager -> controller on
# /usv/reference_switch), so that the switch happens at a defined control step.
# header.stamp: the sim time t_s from which the new /usv/reference_path - the one whose
# header.stamp equals t_s - is tracked. The controller applies that path to the first control
# period starting at or after t_s; in lock-step it answers no odometry from t_s on until the path
# has arrived (for at most its switch_timeout), so the step does not depend on how long planning
# takes. A path whose stamp no switch announced is applied when it arrives (as the planner's).
std_msgs/Header header
string reason      # fault change | corridor exit | plan failed (a stop reference) | ...
