# The fault estimator's false alarms (docs/fault_estimation.md): healthy S3 runs of 600 s, disturbance on,
# rbf_ftc taking the estimator's faults, each run with its own disturbance phase and cruise speed.
# 130 runs x (600 s - the 20 s warm-up) = 20.9 h of healthy running with decisions on.
campaign:
  description: "Fault estimator: healthy running, 130 x 600 s, random disturbance phase and cruise speed"
  base: s3
  execution: core
  duration: 600.0
  replicates: 130
  master_seed: 20261218
  paired: fault_source
  metrics: [est_false_alarms, est_first_false_alarm_s, est_healthy_time_s, rms_ct_before_settled_m]
  factors:
    controller: [rbf_ftc]
    fault_source: [estimated]
    fault: ["none"]
    side: [left]                                      # (no fault: side and onset are unused)
    onset: {variable: t, levels: [0.0]}
    disturbance_phase: {uniform: [0.0, 62.83]}
    controller.reference.cruise_speed: {uniform: [0.5, 1.0]}
