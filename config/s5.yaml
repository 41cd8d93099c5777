# S5 (SPEC §7; paper Fig. 15): track the S2 plan on the Homer harbour chart with a thruster fault.
# map_loader -> planner (/plan_path from `plan_request`, same seed for every controller, so both
# runs track the same path) -> plant + controller + fault_injector, everything recorded.
# The fault: lambda = 0.5 (the paper's proportional fault) on the LEFT thruster once the vessel is
# at y >= 880 m, on the leg that runs north-north-west past the spit's east shore and the
# dolphins off the harbour entrance, with the land on the vessel's port side: losing half the
# left thrust yaws the vessel to port, towards the obstacles (where the paper's Fig. 15 shows
# the traditional MPC colliding).
# One section per node (ROS 2 parameter-file format); `scenario` and `plan_request` are read by
# the scripts only (no node has those names).
# Run:  scripts/run_scenario.sh s5 traditional   |   scripts/run_scenario.sh s5 rbf_ftc
scenario:
  ros__parameters:
    description: "S5: track the planned harbour path, lambda = 0.5 on the left thruster at y = 880 m"
    duration: 0.0          # s of sim time; 0 = from the plan: path length / cruise speed + margin
    duration_margin: 120.0 # s
    settle_time: 30.0      # s, start of the "settled" before-fault window of the metrics

map_loader:
  ros__parameters:
    map_url: "scenario:homer_harbour"

planner:
  ros__parameters:
    default_max_iterations: 5000
    max_time_limit: 60.0

plan_request:
  ros__parameters:
    start: [250.0, 150.0, 0.0]    # x, y (m), yaw (rad): homer_harbour.yaml's start = the plant's initial state
    start_speed: 0.0              # m/s
    goal: [1000.0, 1250.0]        # m: homer_harbour.yaml's goal
    goal_radius: 10.0             # m: the goal region of the acceptance check
    planner: kino_rrt_star_smart
    max_iterations: 5000
    time_limit: 60.0              # s: generous, so the iteration budget decides (same seed, same path)
    seed: 7
    timeout: 180.0

plant_simulator:
  ros__parameters:
    timing: lockstep
    initial_state: [250.0, 150.0, 0.0, 0.0, 0.0, 0.0]   # x, y (m), psi (rad), u, v (m/s), r (rad/s)
    disturbance_enabled: true
    control_period: 0.1
    command_timeout: 2.0
    odom_republish_period: 0.2

controller:
  ros__parameters:
    use_sim_time: true
    timing: lockstep
    wait_for_subscriber: recorder   # start answering once the recorder hears the commands
    wait_for_reference: true    # and once the planned path is known
    reference:
      source: path
      cruise_speed: 0.8
    mpc:
      horizon: 20
      look_ahead: 5.0
      dt: 0.1

fault_injector:
  ros__parameters:
    schedule: ["left proportional 0.5 y>=880"]

recorder:
  ros__parameters:
    use_sim_time: true
