# S6: replanning for the degraded vessel. A berth approach in Homer harbour: from north of the
# pier (230, 330) heading south, between the pier-end dolphin and the dolphin east of it, then a
# right turn of ~135 degrees around the lower dolphin through the 7 m wide gap (hull centre
# space, 3 m clearance each side) between it and the shore, into the berth basin (goal
# (180, 248), radius 6 m). The window: 400 x 400 m of NOAA ENC US5AK5SI at 1 m per cell, its
# south-west corner at Homer-harbour map (900, 700) (the S2/S5 frame), so (230, 330) here is
# (1130, 1030) there.
# The mission_manager makes the plans (the first one from the plant's initial state; with
# `replan` it plans again for the degraded vessel when the fault is announced); the planner's
# output is remapped to /planner/path by run_scenario.sh. The fault and its onset are set per run
# by the campaign (config/campaigns/s6_replanning.yaml); the entry below is a single run's.
# Run:  scripts/run_scenario.sh s6 traditional   |   python scripts/run_core.py s6 traditional
scenario:
  ros__parameters:
    description: "S6: berth approach with a right turn around a dolphin; a thruster fault before it"
    duration: 400.0        # s of sim time (a mission scenario needs one: its plan is made in the run)
    settle_time: 0.0       # s: the run starts on the plan

map_loader:
  ros__parameters:
    map_url: "scenario:homer_harbour?origin=59.599782,-151.412563&size=400,400&resolution=1"

planner:
  ros__parameters:
    default_max_iterations: 5000
    max_time_limit: 60.0

mission_manager:
  ros__parameters:
    use_sim_time: true
    goal: [180.0, 248.0]   # m, in the berth basin
    goal_radius: 6.0       # m
    max_iterations: 5000   # samples K of every plan
    time_limit: 60.0       # s: generous, so the iteration budget decides (the same seed, the same plan)
    seed: 7
    replan: true           # the campaign's factor: false = the first plan only
    replan_delay: 1.0      # s: a replan takes effect 1 s of sim time after the fault's activation
    plan_timeout: 120.0    # s wall

plant_simulator:
  ros__parameters:
    timing: lockstep
    initial_state: [230.0, 330.0, -1.5708, 0.0, 0.0, 0.0]   # x, y (m), psi (rad, south), u, v (m/s), r (rad/s)
    disturbance_enabled: true
    control_period: 0.1
    command_timeout: 60.0        # s wall: the controller waits at a switch while the planner works
    odom_republish_period: 0.2

controller:
  ros__parameters:
    use_sim_time: true
    timing: lockstep
    wait_for_subscriber: recorder   # start answering once the recorder hears the commands
    wait_for_reference: true    # and once the first plan is known
    switch_timeout: 60.0        # s wall: the longest wait at an announced switch
    reference:
      source: path
      cruise_speed: 0.8
    mpc:
      horizon: 20
      look_ahead: 5.0
      dt: 0.1

fault_injector:
  ros__parameters:
    schedule: ["left proportional 0.25 distance>=83.5"]   # 30 m before the tightest turn (the campaign sets it)

recorder:
  ros__parameters:
    use_sim_time: true
