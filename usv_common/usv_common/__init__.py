"""ROS-side helpers shared by the USV nodes: QoS profiles, declared parameters, message conversions, the node main loop."""
