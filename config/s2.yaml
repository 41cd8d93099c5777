# S2 (SPEC §7; paper Figs. 6-7): planning on a real harbour chart. The paper plans on a part of
# the Dalian port chart (2000 x 1500 m, start [250, 100], goal [1560, 260]); here the Homer
# harbour window of NOAA ENC US5AK5SI (src/usv_core/config/homer_harbour.yaml, the same size):
# start (250, 150) heading east south-west of the Homer Spit, goal (1000, 1250) north-east of
# it, so every path rounds the spit's tip.
# One section per node (ROS 2 parameter-file format); `scenario` and `plan_request` are read by
# the scripts only (no node has those names).
# Run:  scripts/run_scenario.sh s2 kino_rrt_star_smart   (or kino_rrt_star, rrt_star_smart, rrt_star)
scenario:
  ros__parameters:
    description: "S2: plan on the Homer harbour chart from (250, 150) to (1000, 1250)"

map_loader:
  ros__parameters:
    map_url: "scenario:homer_harbour"

planner:
  ros__parameters:
    default_max_iterations: 5000
    max_time_limit: 60.0

plan_request:
  ros__parameters:
    start: [250.0, 150.0, 0.0]    # x, y (m), yaw (rad): homer_harbour.yaml's start
    start_speed: 0.0              # m/s: at rest
    goal: [1000.0, 1250.0]        # m: homer_harbour.yaml's goal
    goal_radius: 10.0             # m
    planner: kino_rrt_star_smart  # run_scenario.sh's second argument overrides it
    max_iterations: 5000          # samples K (the paper's larger budget)
    time_limit: 60.0              # s: generous, so the iteration budget decides (same seed, same path)
    seed: 7                       # recorded in plan.yaml and in the planner's log
    timeout: 180.0                # s to wait for the planner's answer

recorder:
  ros__parameters:
    use_sim_time: false
