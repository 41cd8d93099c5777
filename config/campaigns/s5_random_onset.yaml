# S5 that can discriminate, the random-onset arm: as s5_worst_case.yaml, the fault anywhere.
# Pre-registered: this design is committed before the campaign runs; its result is reported whatever it shows (docs/results.md).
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
# Fault rule (random): the fault strikes where the vessel has travelled a distance uniform in
#   [100, 1600] m of the ~1,770 m route, on a side drawn left or right with equal probability;
#   compared with the worst case, it shows how much the placement matters. The plan is each cell's own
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
  description: "S5 random onset: fault anywhere on the route, either side; 6 faults x margin {0.5, 1, 2} m x tracking {path, time}; traditional vs rbf_ftc"
  base: s5
  execution: core
  replicates: 10
  master_seed: 20261219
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
    side: {choice: [left, right]}
    onset: {variable: distance, uniform: [100.0, 1600.0]}
    disturbance_phase: {uniform: [0.0, 62.83]}
