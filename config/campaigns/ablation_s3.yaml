# The ablation of the paper's controller on the S3 line: which part of the improvement belongs to
# the RBF network and which to the fault-tolerant strategy. Pre-registered: this design was
# committed before the campaign ran; its result is reported whatever it shows (docs/results.md).
#
# Design: the 2 x 2 {no network, RBF network} x {no strategy, fault-tolerant strategy} =
#   traditional (nominal MPC), ftc (nominal MPC + strategy), rbf (RBF-MPC), rbf_ftc (RBF-MPC + strategy),
# paired: in each replicate the four controllers see the same fault, side, onset and disturbance phase.
# Cells: proportional faults lambda in {0.75, 0.5, 0.25, 0} and limiting faults T_max in {50, 30, 20} N,
#   on the left or the right thruster: 14 cells x 100 replicates x 4 controllers = 5,600 runs of 200 s.
# Fault rule: the fault is decided at a sim time t_f uniform in [60, 140] s (the vessel has settled on
#   the line by 30 s) and acts from t_f + 0.5 s (the injector's activation delay); >= 60 s after it.
# Disturbance: the paper's tau_w(t + phase), phase uniform over its common period [0, 62.83) s.
# Primary metric: RMS cross-track error after the fault (rms_ct_after_m). Secondary: max |e_ct| after
#   the fault, RMS yaw deviation after it, RMS e_ct before it (settled, from 30 s), leaving the corridor.
# Comparison: per cell and pooled over cells, the paired ratio of each controller to the traditional
#   MPC (ratio of means, 95 % paired-bootstrap interval; median of per-replicate ratios). The strategy's
#   share: ftc / traditional and rbf_ftc / rbf; the network's: rbf / traditional and rbf_ftc / ftc.
# The paper's claim (Figs. 8-14): the RBF-MPC with the strategy tracks after a fault far better than the
#   traditional MPC (the SPEC's S3 target: ratio <= 0.5). Expected to fail where the fault cannot matter:
#   a 50 N cap does not bind at 0.8 m/s (~38 N needed per thruster), lambda = 0.75 is mild.
campaign:
  description: "Ablation on the S3 line: {no network, RBF} x {no strategy, strategy}, 7 faults x 2 sides, 100 paired replicates"
  base: s3
  execution: core
  duration: 200.0
  replicates: 100
  master_seed: 20261216
  paired: controller
  metrics: [rms_ct_after_m, max_ct_after_m, rms_yaw_after_rad, rms_ct_before_settled_m, left_corridor, fault_time_s]
  factors:
    controller: [traditional, ftc, rbf, rbf_ftc]
    fault: ["proportional 0.75", "proportional 0.5", "proportional 0.25", "proportional 0",
            "limiting 50", "limiting 30", "limiting 20"]
    side: [left, right]
    onset: {variable: t, uniform: [60.0, 140.0]}
    disturbance_phase: {uniform: [0.0, 62.83]}
