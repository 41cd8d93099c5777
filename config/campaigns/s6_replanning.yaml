# S6 replanning comparison, pre-registered (docs/replanning.md): the same fault, onset and
# disturbance phase run with the mission manager's replanning off and on (paired per replicate),
# with the fault announced by the injector and, in a second cell, estimated by the fault
# estimator (the mission manager and the controller then hear /usv/fault_estimate).
# Primary outcome: a run is unsafe if it has a collision or leaves the safety corridor; the
# proportion of unsafe runs per arm with Wilson 95 % intervals and the paired discordant counts.
campaign:
  description: "S6 berth approach: left thruster at 0.25 before the tightest turn, replanning off vs on, fault announced or estimated"
  base: s6
  execution: core
  duration: 400.0
  replicates: 100
  master_seed: 20261216
  paired: mission_manager.replan
  metrics: [collisions, left_corridor, time_outside_corridor_s, min_clearance_m, max_ct_after_m,
            goal_reached, time_to_goal_s, fault_time_s]
  factors:
    mission_manager.replan: [false, true]
    controller: [traditional]
    fault_source: [announced, estimated]
    fault: ["proportional 0.25"]
    side: [left]
    onset: {rule: tightest_turn, lead: {uniform: [20.0, 60.0]}}
    disturbance_phase: {uniform: [0.0, 125.66]}
