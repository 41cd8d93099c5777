# The plant + recorder demo (scripts/run_mission.sh, until the full S5 mission replaces it):
# lock-step plant with the paper's disturbance, a constant-thrust responder (60 N / 60 N, see
# scripts/lib/thrust_responder.py), a proportional fault lambda = 0.5 on the right thruster at
# t = 30 s, everything recorded. One section per node (ROS 2 parameter-file format).
plant_simulator:
  ros__parameters:
    mode: lockstep
    initial_state: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]   # x, y (m), psi (rad), u, v (m/s), r (rad/s)
    disturbance_enabled: true
    control_period: 0.1          # s
    command_timeout: 2.0         # wall s
    odom_republish_period: 0.2   # wall s
    max_sim_time: 60.0           # s (run_mission.sh --duration overrides)

fault_injector:
  ros__parameters:
    use_sim_time: true
    schedule: ["right proportional 0.5 t>=30"]

recorder:
  ros__parameters:
    flush_period: 0.1            # wall s
