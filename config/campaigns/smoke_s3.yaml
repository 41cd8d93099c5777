# A small campaign of the S3 line: two controllers paired over 2 faults x 2 sides x 2 replicates,
# random onset and disturbance phase (the test suite runs it, and it shows the format).
campaign:
  description: "Smoke test: S3 line, 2 faults x 2 sides, traditional vs rbf_ftc, 2 replicates"
  base: s3
  execution: core
  duration: 40.0
  replicates: 2
  master_seed: 7
  paired: controller
  metrics: [rms_ct_after_m, max_ct_after_m, rms_ct_before_settled_m, fault_time_s]
  factors:
    controller: [traditional, rbf_ftc]
    fault: ["proportional 0.5", "limiting 30"]
    side: [left, right]
    onset: {variable: t, uniform: [15.0, 25.0]}
    disturbance_phase: {uniform: [0.0, 125.66]}
