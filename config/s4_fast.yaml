# S4 at 1.0 m/s (beyond SPEC §7, which uses 0.8 m/s): as S4, but at a cruise speed where the 50 N
# limit binds (straight running at 1.0 m/s needs ~54 N per thruster; at 0.8 m/s ~38 N, so S4 at
# the default speed never reaches the limit in steady state). Right thruster limited at x = 100 m.
# One section per node (ROS 2 parameter-file format); `scenario` is read by
# scripts/run_scenario.sh and scripts/scenario_metrics.py only (no node has that name).
# Run:  scripts/run_scenario.sh s4_fast traditional   |   scripts/run_scenario.sh s4_fast rbf_ftc
scenario:
  ros__parameters:
    description: "S4 at 1.0 m/s: line y = 0 from [0, 5] m, T_fault_max = 50 N on the right thruster at x = 100 m"
    duration: 230.0        # s of sim time (the plant's max_sim_time)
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
      cruise_speed: 1.0
    mpc:
      horizon: 20
      look_ahead: 5.0
      dt: 0.1

fault_injector:
  ros__parameters:
    schedule: ["right limiting 50 x>=100"]

recorder:
  ros__parameters:
    use_sim_time: true
