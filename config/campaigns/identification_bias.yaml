# The RBF network's yaw-thrust slopes against the true model error, for today's training and the
# candidate fixes of its bias. Pre-registered: this design was committed before it ran; its result
# is reported whatever it shows (docs/results.md, "The identification bias").
#
# Why: trained in closed loop, the network learns d nn_r/d T_l, d nn_r/d T_r several times the true
#   model error's (about +/-0.0043 rad/s^2 per N): the MPC's differential thrust counters the
#   disturbance's yaw moment, so the thrust feature is correlated with the part of the target the
#   nominal model cannot explain, and RLS credits the disturbance to the thrust.
# Factors (crossed, 25 variants): rbf.dither in {0, 1, 2, 4, 8} N (excitation: a seeded white dither
#   on the differential thrust, trained on) x rbf.bias_drift in {0, 1e-4, 1e-3, 1e-2, 1e-1} (an
#   explicit disturbance state: the bias row estimated as a random walk). Reference: dither 0,
#   bias_drift 0 = today's training.
# Replicates: 20, paired (every variant sees the same 20 disturbance phases): replicate r's phase
#   uniform over [0, 62.83) s from SeedSequence([master_seed, r]); controller.rbf.dither_seed = r.
# Run: S3 (config/s3.yaml, its fault schedule) in the core loop, mode rbf, until the fault's onset
#   (~94.6 s); before it rbf and rbf_ftc are the same controller.
# Metrics, per replicate: (1) learned / true slope for T_l and T_r, each read at t = 60, 70, 80, 90 s
#   at q* = the mean features [u, v, r, T_l, T_r] of the preceding 10 s (learned: the network's
#   Jacobian; true: central differences of the real vs nominal RK4 step, both at q*), averaged over
#   the four times; (2) RMS cross-track error before the fault, settled (from 30 s to the onset).
# Acceptance of a variant: (a) for both slopes, the mean ratio's 95 % bootstrap interval (BCa, 2000
#   resamples, seeded) inside [0.75, 1.25], and >= 16 of the 20 replicates with both ratios inside
#   [0.75, 1.25]; (b) RMS before the fault: the paired ratio variant / today (ratio of means) with
#   the upper end of its 95 % paired-bootstrap interval <= 1.05.
# Decision: defaults change only to a variant that passes; among those, bias_drift alone (no
#   actuator cost) first, then the smallest dither, then the smallest bias_drift.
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
    controller.rbf.dither: [0.0, 1.0, 2.0, 4.0, 8.0]
    controller.rbf.bias_drift: [0.0, 1.0e-4, 1.0e-3, 1.0e-2, 1.0e-1]
