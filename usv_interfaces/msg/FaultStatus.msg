# The active thruster faults (latched on /usv/fault, transient-local). Empty = healthy.
std_msgs/Header header
ThrusterFault[] faults
