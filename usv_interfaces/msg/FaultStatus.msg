# The active thruster faults (latched on /usv/fault, transient-local). Empty = healthy.
# header.stamp: the sim time from which they act (the first control period starting at or after
# it; 0 = the next period). The fault_injector announces a fault activation_delay after deciding it.
std_msgs/Header header
ThrusterFault[] faults
