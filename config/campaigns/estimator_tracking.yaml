# The tracking cost of estimating the fault (docs/fault_estimation.md): estimator_faults' first 20
# replicates (the same master seed and cells: the same onsets and disturbance phases), rbf_ftc told
# the fault (announced) or taking the estimator's (estimated), paired per replicate.
campaign:
  description: "Fault estimator: tracking, rbf_ftc announced vs estimated, 10 fault cells x 20 paired replicates"
  base: s3
  execution: core
  duration: 100.0
  replicates: 20
  master_seed: 20261217
  paired: fault_source
  metrics: [rms_ct_after_m, max_ct_after_m, rms_yaw_after_rad, est_detection_delay_s, fault_time_s]
  factors:
    controller: [rbf_ftc]
    fault_source: [announced, estimated]
    fault: ["proportional 0.25", "proportional 0.5", "proportional 0.75", "limiting 20", "limiting 30"]
    side: [left, right]
    onset: {variable: t, uniform: [35.0, 60.0]}       # s: after the 20 s warm-up and the approach to the line
    disturbance_phase: {uniform: [0.0, 62.83]}        # s: one common period of the disturbance
