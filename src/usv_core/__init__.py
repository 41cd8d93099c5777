"""ROS-free core of the USV stack after Song et al. 2023 (J. Mar. Sci. Eng. 11, 1107).

Nothing in this package imports rclpy: the ROS nodes in usv_*_pkg are thin wrappers around it.
"""
