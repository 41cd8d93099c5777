# Follow-up of config/campaigns/identification_bias.yaml, written after its first eight rows and before
# this ran: the differential dither (rbf.dither) brings d nn_r/d T_r to the true slope but leaves
# d nn_r/d T_l ~2x: it excites only T_r - T_l, and in closed loop the sum T_l + T_r barely varies,
# so the slope along the sum (true: 0) stays unidentified. This adds a dither on both thrusts alike
# (rbf.dither_common, the surge force). Same replicates, metrics and acceptance rule as the parent
# design (its comments); reported whatever it shows (docs/results.md, "The identification bias").
# Factors: rbf.dither in {0, 2} N x rbf.dither_common in {0, 2, 4} N, bias_drift 0.
identification:
  scenario: s3
  mode: rbf
  replicates: 20
  master_seed: 20261217
  times: [60.0, 70.0, 80.0, 90.0]
  window: 10.0
  settle_time: 30.0
  tolerance: 0.25
  min_replicates_within: 16
  rms_tolerance: 0.05
  factors:
    controller.rbf.dither: [0.0, 2.0]
    controller.rbf.dither_common: [0.0, 2.0, 4.0]
