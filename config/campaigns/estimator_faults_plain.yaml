# Robustness of the fault estimator without its disturbance model (docs/fault_estimation.md): as
# estimator_faults (same master seed and cells, so replicate r has the same onset and disturbance
# phase), the estimated runs only, 20 replicates, the calibration fitting no disturbance frequencies.
campaign:
  description: "Fault estimator without the disturbance frequencies: estimator_faults' first 20 replicates, estimated"
  base: s3
  execution: core
  duration: 100.0
  replicates: 20
  master_seed: 20261217
  paired: fault_source
  metrics: [rms_ct_after_m, est_detection_delay_s, est_isolation_correct, est_lambda_error_10s,
            est_tmax_error_10s, est_false_alarms, est_healthy_time_s]
  factors:
    controller: [rbf_ftc]
    fault_source: [estimated]
    fault: ["proportional 0.25", "proportional 0.5", "proportional 0.75", "limiting 20", "limiting 30"]
    side: [left, right]
    onset: {variable: t, uniform: [35.0, 60.0]}
    disturbance_phase: {uniform: [0.0, 62.83]}
    fault_estimator.surge_frequencies: [[]]
    fault_estimator.yaw_frequencies: [[]]
