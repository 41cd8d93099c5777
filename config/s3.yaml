# S3 (SPEC §7; paper Figs. 8-11): straight-line tracking from [0, 5] m at [0.5, 0] m/s with the
# paper's disturbance; proportional fault lambda = 0.5 on the right thruster at x = 75 m.
# One section per node (ROS 2 parameter-file format); `scenario` is read by
# scripts/run_scenario.sh and scripts/scenario_metrics.py only (no node has that name).
# Run:  scripts/run_scenario.sh s3 traditional   |   scripts/run_scenario.sh s3 rbf_ftc
scenario:
  ros__parameters:
    description: "S3: line y = 0 from [0, 5] m, lambda = 0.5 on the right thruster at x = 75 m"
    duration: 250.0        # s of sim time (the plant's max_sim_time)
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
      source: line
      line_origin: [0.0, 0.0]
      line_heading: 0.0
      cruise_speed: 0.8
    mpc:
      horizon: 20
      look_ahead: 5.0
      dt: 0.1

fault_injector:
  ros__parameters:
    schedule: ["right proportional 0.5 x>=75"]

recorder:
  ros__parameters:
    use_sim_time: true
