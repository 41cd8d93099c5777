# The mission manager's state (published on /mission_manager/status after every change and once
# a second).
uint8 WAITING=0        # for the first odometry, or for /plan_path to come up
uint8 PLANNING=1       # the first plan is being made
uint8 TRACKING=2       # the controller tracks a plan for the vessel's current condition
uint8 REPLANNING=3     # a new plan is being made; the previous one is tracked meanwhile
uint8 STOPPED=4        # no feasible plan: the vessel was told to stop (a stop reference)
uint8 GOAL_REACHED=5

# error_code values (the last problem; OK once a plan is tracked again)
uint8 OK=0
uint8 PLAN_FAILED=1           # /plan_path answered plan_error_code (PlanPath codes), message says why
uint8 PLANNER_UNAVAILABLE=2   # /plan_path did not come up or answer within plan_timeout (BUSY included)
uint8 FAULT_REJECTED=3        # a fault message was refused (unknown thruster, kind, value): previous faults kept
uint8 ODOMETRY_REJECTED=4     # an odometry message was refused (frame, non-finite, quaternion)

std_msgs/Header header        # sim time of the latest odometry
uint8 state
uint8 error_code
uint8 plan_error_code         # the last /plan_path error code (PlanPath.Response: SUCCESS = 0 ...)
string message
string faults                 # the vessel condition the tracked plan is for ("healthy", "left ...")
string trigger                # what caused the last (re)plan: start | fault change | corridor exit
uint32 plans                  # plans tracked so far (the first included)
uint32 failed_plans
float64 switch_time           # s sim, when the last announced reference takes effect
float64 planning_time         # s wall, the planner's time of the last plan
float64 latency               # s wall, trigger known -> new reference published (last replan)
PlanningLimits limits         # the limits of the tracked plan
