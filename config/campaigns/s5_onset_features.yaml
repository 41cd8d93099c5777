# The network's thrust features at S5's onset. Pre-registered: committed before the campaign runs;
# its result is reported whatever it shows (docs/results.md, "The thrust features at S5's onset").
#
# Why: with the commanded thrust as the network's feature, S5's fault onset once brought 1 s of
#   thrust chatter (-35 ... +100 N, the left thruster reversing): the network had learned a spurious
#   yaw slope in closed loop, and extrapolated to the commands a fault calls for it reversed the
#   model's yaw authority. The delivered thrust (lam .* T) became the feature. The training dither
#   (2 N differential + 2 N common) removes the spurious slope at its cause (docs/results.md, the
#   identification bias): does the commanded feature then onset without a reversal?
# Design: variant {delivered (today), commanded (controller.rbf.thrust_feature: commanded),
#   delivered_dithered, commanded_dithered (each with controller.rbf.dither = dither_common = 2 N)},
#   all four paired: in each replicate they see the same fault, side, onset, disturbance phase and
#   dither seed; the RBF-MPC with the strategy (rbf_ftc: only under the strategy do the two features
#   differ, and only with a proportional fault); cells: lambda in {0.5, 0.25, 0} = 3 cells x 10
#   replicates x 4 = 120 core-loop runs of S5 (its plan, chart and disturbance), each 1,700 s of sim time.
# Fault rule: decided at t uniform in [1400, 1600] s (S5's own onset, 1596.2 s, is inside), acting
#   0.5 s later, on a side drawn left or right with equal probability.
# Disturbance: the paper's tau_w(t + phase), phase uniform over [0, 62.83) s. Dither seed: drawn per
#   replicate from 0..9 (only the dithered variants use it). Master seed 20261221.
# Primary outcome: a thrust reversal, a command below 0 N in the 10 s after the fault
#   (thrust_reversal_after_fault), per variant and fault (Wilson 95 % intervals; paired discordant
#   counts commanded vs delivered). Secondary: the least and largest command and the commands' total
#   variation in those 10 s, the least command in the 10 s before (a control), RMS and max |e_ct| and
#   RMS yaw after the fault (paired ratios, 95 % paired-bootstrap intervals), collisions.
# The check passes if commanded_dithered has no reversal in any of its 30 runs.
# Decision on the default feature: it becomes commanded only if, with today's training (no dither),
#   commanded has no reversal in any run and its pooled RMS e_ct after the fault, commanded /
#   delivered, has a 95 % upper bound below 1; otherwise it stays delivered. The dither is not a
#   default (docs/results.md, the dither after a fault), so the dithered variants alone do not change it.
campaign:
  description: "The network's thrust features at S5's onset: delivered vs commanded, with and without the 2 N + 2 N training dither; rbf_ftc, lambda {0.5, 0.25, 0}, 10 paired replicates"
  base: s5
  execution: core
  duration: 1700.0
  replicates: 10
  master_seed: 20261221
  paired: variant
  metrics: [thrust_reversal_after_fault, min_cmd_after_fault_n, max_cmd_after_fault_n,
            cmd_variation_after_fault_n, min_cmd_before_fault_n, rms_ct_after_m, max_ct_after_m,
            rms_yaw_after_rad, collisions, fault_time_s]
  factors:
    variant:
      delivered: {}
      commanded: {controller.rbf.thrust_feature: commanded}
      delivered_dithered: {controller.rbf.dither: 2.0, controller.rbf.dither_common: 2.0}
      commanded_dithered: {controller.rbf.thrust_feature: commanded, controller.rbf.dither: 2.0,
                           controller.rbf.dither_common: 2.0}
    controller: [rbf_ftc]
    fault: ["proportional 0.5", "proportional 0.25", "proportional 0"]
    side: {choice: [left, right]}
    onset: {variable: t, uniform: [1400.0, 1600.0]}
    disturbance_phase: {uniform: [0.0, 62.83]}
    controller.rbf.dither_seed: {choice: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]}
