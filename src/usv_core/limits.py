"""Plausibility limits shared by the core's input checks."""

#: m: no chart is that large. A map origin, path point or measured position beyond it is refused
#: as a broken sensor, a unit error or a corrupt file (one such sample would otherwise make a
#: map's queries, the MPC's QP or the fault triggers meaningless).
MAX_COORDINATE = 1e7

#: m/s and rad/s: a measured velocity beyond these (~15 times the vessel's top speed) is refused
#: the same way, by the controller and the fault estimator.
MAX_SPEED = 20.0
MAX_YAW_RATE = 10.0

#: poses: the longest reference path the controller takes (a 200 km route at 1 m spacing). A
#: longer /usv/reference_path is refused, naming this limit, before it is converted, so one
#: message cannot hold the control loop for seconds (docs/security.md).
MAX_PATH_POSES = 200_000
