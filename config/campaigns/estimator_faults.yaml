# The fault estimator's acceptance on faults (docs/fault_estimation.md): S3's line, disturbance on,
# rbf_ftc taking the estimator's faults. Five faults x two sides = 10 cells x 100 replicates. The
# tracking comparison with the announced fault: estimator_tracking.yaml (its first 20 replicates).
campaign:
  description: "Fault estimator: 3 proportional + 2 limiting faults x 2 sides, rbf_ftc with estimated faults, 100 replicates"
  base: s3
  execution: core
  duration: 100.0
  replicates: 100
  master_seed: 20261217
  paired: fault_source
  metrics: [rms_ct_after_m, max_ct_after_m, est_detection_delay_s, est_isolation_correct,
            est_lambda_error_10s, est_tmax_error_10s, est_false_alarms, est_healthy_time_s, fault_time_s,
            est_reference_s]
  factors:
    controller: [rbf_ftc]
    fault_source: [estimated]
    fault: ["proportional 0.25", "proportional 0.5", "proportional 0.75", "limiting 20", "limiting 30"]
    side: [left, right]
    onset: {variable: t, uniform: [35.0, 60.0]}       # s: after the 20 s warm-up and the approach to the line
    disturbance_phase: {uniform: [0.0, 62.83]}        # s: one common period of the disturbance
