# S5 that can discriminate: the fault placed where it can do harm. Pre-registered: this design is
# committed before the campaign runs; its result is reported whatever it shows (docs/results.md).
#
# Design: the traditional MPC and the RBF-MPC with the strategy (the paper's S5 comparison),
#   paired: in each replicate both see the same fault, onset and disturbance phase, on the same plan.
# Cells: faults lambda in {0.5, 0.25, 0} and T_max in {50, 30, 20} N x the planner's safety margin
#   {0.5, 1.0, 2.0} m (the vessel's hull.safety_margin: the plan keeps hull radius + margin from the
#   chart, and the corridor of the metrics is the margin) x the reference tracking {path (path
#   following), time (the plan's clock, eq. 22's x_ref(t))}: 36 cells x 10 replicates x 2 = 720
#   core-loop runs of the whole mission (the plan's duration + 60 s). The chart is S5's Homer harbour
#   window rasterised at 0.5 m (at S5's 2 m the margins 0.5 and 1.0 m give the same plan: the
#   clearance a 2 m grid resolves moves in 2 m steps).
# Fault rule (worst case): the fault strikes at the plan's point of minimum clearance, lead uniform in
#   [0, 20] m before it (a distance>= trigger on the travelled distance), on the side of the nearest
#   obstacle there (losing thrust on a side yaws the hull towards it). The plan is each cell's own
#   (the margin changes it), planner seed 7 as in S5.
# Disturbance: the paper's tau_w(t + phase), phase uniform over its common period [0, 62.83) s.
# Primary outcomes: P(collision) and P(leaving the corridor) per cell and controller (Wilson 95 %
#   intervals; paired discordant counts). Secondary: the minimum clearance after the fault (paired
#   ratio rbf_ftc / traditional with its bootstrap interval), max and RMS |e_ct| after the fault,
#   the time outside the corridor.
# The paper's claim (Figs. 15-17): after the fault the RBF-MPC with the strategy keeps to the planned,
#   collision-free path and the traditional MPC deviates from it. Expected to discriminate at small
#   margins and severe faults; at the 2 m margin with lambda = 0.5 today's S5 found no collision
#   for either controller.
campaign:
  description: "S5 worst case: fault at the plan's least clearance, toward the obstacle; 6 faults x margin {0.5, 1, 2} m x tracking {path, time}; traditional vs rbf_ftc"
  base: s5
  execution: core
  replicates: 10
  master_seed: 20261218
  paired: controller
  metrics: [collisions, left_corridor, min_clearance_after_fault_m, min_clearance_m, max_ct_after_m,
            rms_ct_after_m, time_outside_corridor_s, fault_time_s]
  factors:
    controller: [traditional, rbf_ftc]
    fault: ["proportional 0.5", "proportional 0.25", "proportional 0",
            "limiting 50", "limiting 30", "limiting 20"]
    map_loader.map_url: ["scenario:homer_harbour?resolution=0.5"]
    vessel.hull.safety_margin: [0.5, 1.0, 2.0]
    controller.reference.tracking: [path, time]
    side: {rule: toward_obstacle}
    onset: {rule: min_clearance, lead: {uniform: [0.0, 20.0]}}
    disturbance_phase: {uniform: [0.0, 62.83]}
