# S4 on a dog-leg (beyond SPEC §7): the straight S4 line bends 40 degrees to the left at x = 80 m,
# so a thrust cap binds transiently in the turn as well as at speed. Waypoints (0, 0) -> (80, 0)
# -> (194.91, 96.42) m: a 150 m second leg, longer than a 200 s run travels after the turn at
# 1.0 m/s. Default fault: T_fault_max = 30 N on the right thruster (the one a left turn needs)
# 10 m before the turn; the campaign config/campaigns/s4_binding.yaml varies the cap, the speed,
# the side and the onset.
# One section per node (ROS 2 parameter-file format); `scenario` is read by
# scripts/run_scenario.sh and scripts/scenario_metrics.py only (no node has that name).
# Run:  scripts/run_scenario.sh s4_dogleg traditional   |   scripts/run_scenario.sh s4_dogleg rbf_ftc
scenario:
  ros__parameters:
    description: "S4 dog-leg: 40 deg left turn at x = 80 m, T_fault_max = 30 N on the right thruster at x = 70 m"
    duration: 200.0        # s of sim time (the plant's max_sim_time)
    settle_time: 30.0      # s, start of the "settled" before-fault window of the metrics

plant_simulator:
  ros__parameters:
    timing: lockstep
    initial_state: [0.0, 5.0, 0.0, 0.5, 0.0, 0.0]   # x, y (m), psi (rad), u, v (m/s), r (rad/s)
    disturbance_enabled: true
    control_period: 0.1
    command_timeout: 2.0
    odom_republish_period: 0.2

controller:
  ros__parameters:
    use_sim_time: true
    timing: lockstep
    wait_for_subscriber: recorder   # start answering once the recorder hears the commands
    reference:
      source: waypoints
      waypoints: [0.0, 0.0, 80.0, 0.0, 194.90666646784672, 96.41814145298089]
      cruise_speed: 0.8
    mpc:
      horizon: 20
      look_ahead: 5.0
      dt: 0.1

fault_injector:
  ros__parameters:
    schedule: ["right limiting 30 x>=70"]

recorder:
  ros__parameters:
    use_sim_time: true
