# False alarms of the fault estimator without its disturbance model (docs/fault_estimation.md): as
# estimator_healthy's first 20 replicates (same draws), the calibration fitting no disturbance frequencies.
campaign:
  description: "Fault estimator without the disturbance frequencies: healthy running, 20 x 600 s"
  base: s3
  execution: core
  duration: 600.0
  replicates: 20
  master_seed: 20261218
  paired: fault_source
  metrics: [est_false_alarms, est_first_false_alarm_s, est_healthy_time_s, rms_ct_before_settled_m]
  factors:
    controller: [rbf_ftc]
    fault_source: [estimated]
    fault: ["none"]
    side: [left]
    onset: {variable: t, levels: [0.0]}
    disturbance_phase: {uniform: [0.0, 62.83]}
    controller.reference.cruise_speed: {uniform: [0.5, 1.0]}
    fault_estimator.surge_frequencies: [[]]
    fault_estimator.yaw_frequencies: [[]]
