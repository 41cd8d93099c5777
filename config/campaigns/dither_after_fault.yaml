# What the identification dither does after a fault. Pre-registered: committed before the campaign
# runs; its result is reported whatever it shows (docs/results.md, "The dither after a fault").
#
# Why: a 2 N differential + 2 N common training dither (controller.rbf.dither, .dither_common) brings
#   the network's yaw-thrust slopes within 25 % of the true model error at an unchanged RMS before
#   the fault (docs/results.md, the identification bias). It changes every command of the rbf and
#   rbf_ftc modes, so before it becomes the default, what it does after a fault is measured here.
# Design: variant {plain (no dither), dithered (2 N + 2 N)}, paired: in each replicate both variants
#   see the same fault, side, onset, disturbance phase and dither seed; cells: controller {rbf_ftc, rbf}
#   x the ablation's faults (lambda in {0.75, 0.5, 0.25, 0}, T_max in {50, 30, 20} N) x side
#   = 28 cells x 20 replicates x 2 = 1,120 core-loop runs of 200 s on the S3 line.
# Fault rule: decided at t uniform in [60, 140] s, acting 0.5 s later (as the ablation).
# Disturbance: the paper's tau_w(t + phase), phase uniform over [0, 62.83) s. Dither seed: drawn per
#   replicate from 0..19 (controller.rbf.dither_seed; only the dithered runs use it).
# Primary metric: RMS cross-track error after the fault. Secondary: max |e_ct| after it, RMS yaw
#   deviation after it, RMS e_ct before it (settled), leaving the +-2 m corridor.
# Comparison: paired ratio dithered / plain (ratio of means, 95 % paired-bootstrap interval), per cell
#   and pooled per controller.
# Decision: the dither becomes the default (RBFConfig dither = dither_common = 2.0) only if, for both
#   controllers, the pooled ratio's upper bound is <= 1.05 after the fault and before it, no cell's
#   upper bound exceeds 1.10 after the fault, and no cell has more dithered than plain runs leaving the
#   corridor; otherwise the defaults stay 0 and the dither stays an option.
campaign:
  description: "The training dither after a fault: plain vs 2 N + 2 N dither, rbf_ftc and rbf, 7 faults x 2 sides, 20 paired replicates"
  base: s3
  execution: core
  duration: 200.0
  replicates: 20
  master_seed: 20261220
  paired: variant
  metrics: [rms_ct_after_m, max_ct_after_m, rms_yaw_after_rad, rms_ct_before_settled_m, left_corridor, fault_time_s]
  factors:
    variant:
      plain: {}
      dithered: {controller.rbf.dither: 2.0, controller.rbf.dither_common: 2.0}
    controller: [rbf_ftc, rbf]
    fault: ["proportional 0.75", "proportional 0.5", "proportional 0.25", "proportional 0",
            "limiting 50", "limiting 30", "limiting 20"]
    side: [left, right]
    onset: {variable: t, uniform: [60.0, 140.0]}
    disturbance_phase: {uniform: [0.0, 62.83]}
    controller.rbf.dither_seed: {choice: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19]}
