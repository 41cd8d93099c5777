# Thrust of the two fixed stern thrusters (SPEC §4).
# On /usv/thrust_cmd: what the controller asks for; header.stamp = the odometry time it answers.
# On /usv/thrust_actual: what the thrusters really delivered (after faults and saturation).
std_msgs/Header header
float64 left    # N, left thruster (positive = forward)
float64 right   # N, right thruster (positive = forward)
