# S4 where the cap binds: a grid of thrust cap x cruise speed on the dog-leg (config/s4_dogleg.yaml:
# a 40 degree left turn at x = 80 m), the fault placed just before the turn. Pre-registered: this
# design was committed before the campaign ran; its result is reported whatever it shows
# (docs/results.md).
#
# Design: the four controllers of the ablation - traditional (nominal MPC), ftc (nominal MPC + the
#   strategy), rbf (RBF-MPC), rbf_ftc (RBF-MPC + the strategy) - paired: in each replicate the four
#   see the same fault, side, onset and disturbance phase.
# Cells: caps T_max in {50, 40, 30, 20} N x cruise speeds {0.6, 0.8, 1.0} m/s x the faulted thruster
#   {left, right}: 24 cells x 20 replicates x 4 controllers = 1,920 core-loop runs of 200 s.
#   Straight running needs ~23 / 38 / 54 N per thruster at 0.6 / 0.8 / 1.0 m/s, so the cap binds in
#   steady state where it is below that, and only in the turn (or not at all) above it.
# Fault rule: the limiting fault is decided when the vessel passes x uniform in [60, 75] m (5-20 m
#   before the turn at x = 80 m) and acts 0.5 s later (the injector's activation delay). The left turn
#   needs more right thrust than left: a right fault opposes the turn, a left fault the recovery from it.
# Disturbance: the paper's tau_w(t + phase), phase uniform over its common period [0, 62.83) s.
# Primary metric: RMS cross-track error after the fault (rms_ct_after_m). Secondary: the speed made
#   good along the path after the fault (speed_after_mps), RMS yaw deviation after it, max |e_ct| after
#   it, leaving the +-2 m corridor; RMS e_ct before it (settled, from 30 s) as the check that the
#   controllers start alike.
# Comparison: per cell and pooled over cells, the paired ratio of each controller to the traditional
#   MPC (ratio of means, 95 % paired-bootstrap interval); the network's share rbf_ftc / ftc.
# The paper's claim (Figs. 12-14): after a limiting fault the RBF-MPC with the strategy tracks better
#   than the traditional MPC. Expected to fail where the cap cannot bind - 50 N at 0.6 and 0.8 m/s,
#   40 N at 0.6 m/s: ratios of 1 there are the design's negative control.
campaign:
  description: "S4 on the dog-leg: cap {50, 40, 30, 20} N x speed {0.6, 0.8, 1.0} m/s x side, fault before the turn, 20 paired replicates"
  base: s4_dogleg
  execution: core
  duration: 200.0
  replicates: 20
  master_seed: 20261217
  paired: controller
  metrics: [rms_ct_after_m, speed_after_mps, rms_yaw_after_rad, max_ct_after_m, left_corridor,
            rms_ct_before_settled_m, fault_time_s]
  factors:
    controller: [traditional, ftc, rbf, rbf_ftc]
    fault: ["limiting 50", "limiting 40", "limiting 30", "limiting 20"]
    controller.reference.cruise_speed: [0.6, 0.8, 1.0]
    side: [left, right]
    onset: {variable: x, uniform: [60.0, 75.0]}
    disturbance_phase: {uniform: [0.0, 62.83]}
