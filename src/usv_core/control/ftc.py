"""The fault-tolerant strategy (SPEC §6; paper §3.4, eq. 28-34).

Given the active faults (what /usv/fault says, the paper's assumption that the fault is known):

* proportional fault (eq. 28-31): the MPC predicts with the delivered thrust u_f = [T_h, lam T_f],
  i.e. the prediction model's input is multiplied by the effectiveness vector lam;
* limiting fault (eq. 32-34): the MPC's bound for that thruster is the reduced T_fault_max.

The traditional MPC and the RBF-MPC without the strategy use lam = [1, 1] and the healthy bounds.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from usv_core.faults import FaultState
from usv_core.vessel import ThrusterParams


@dataclasses.dataclass(frozen=True)
class StrategyOutput:
    effectiveness: np.ndarray  # (2,) lam_l, lam_r in the prediction model (eq. 31)
    lower: np.ndarray          # (2,) N, thrust lower bounds (eq. 34)
    upper: np.ndarray          # (2,) N, thrust upper bounds (eq. 34)


def healthy_strategy(thrusters: ThrusterParams) -> StrategyOutput:
    """No fault knowledge: the nominal input map and the healthy bounds."""
    return StrategyOutput(np.ones(2), np.full(2, thrusters.min_thrust), np.full(2, thrusters.max_thrust))


def fault_tolerant_strategy(faults: FaultState, thrusters: ThrusterParams) -> StrategyOutput:
    """Eq. 31 (lam in the model) and eq. 34 (reduced bounds) for the active faults."""
    lower, upper = faults.bounds(thrusters)
    return StrategyOutput(faults.effectiveness(), lower, upper)
