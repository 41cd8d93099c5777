"""The planning limits of a degraded vessel, derived from the vessel model and its thruster faults.

The planning model (SPEC §2, eq. 6) is a unicycle whose bounds in vessel.yaml (`planning`) are
the healthy vessel's. With thruster faults (usv_core.faults.FaultState: thruster i delivers
lam_i T_i with T_i in [lo_i, hi_i], eq. 28-34) the vessel can do less, and what it can do follows
from the controller's nominal model (vessel.yaml `nominal_model`, `thrusters`), taken without
sway as the unicycle has none:

    tau_u = T_l + T_r = m11 u1 + d11(v) v,        tau_r = arm (T_r - T_l) = m33 u2 + d33(w) w

with d11(v) = -(Xu + Xuu v), d33(w) = -(Nr + Nrr |w|), against the delivered-thrust bounds
lo'_i = lam_i lo_i, hi'_i = lam_i hi_i. The steering function's manoeuvres are straights
(w = 0, accelerating at u1) and turns at constant speed (u1 = 0); the worst case of each must fit:

1. Straight ahead (T_l = T_r): accelerating at a_max at v_max needs
   m11 a_max + d11(v_max) v_max <= F_up = 2 min(hi'_l, hi'_r). The healthy pair (v_max, a_max)
   is scaled by the largest s_v <= 1 that fits (a quadratic in s_v): the degraded vessel keeps
   the healthy limits' reserve for steering, at a lower speed. Braking from rest needs
   m11 |a_min| <= -F_dn = -2 max(lo'_l, lo'_r): |a_min| is capped by it.
2. Turning at a constant speed v in [0, v_max] (a turn on the spot included): the surge force
   tau_u(v) = d11(v) v stays, so the yaw moment to the left is arm min(2 hi'_r - tau_u(v),
   tau_u(v) - 2 lo'_l) - at every such speed at least M_L = arm min(2 hi'_r - tau_u(v_max),
   -2 lo'_l) (M_R: l and r exchanged). A left turn ramps its yaw rate up at alpha_max to the peak w_max,
   needing m33 alpha_max + d33(w_max) w_max <= M_L; a right turn likewise -alpha_min and -w_min
   against M_R. Each direction's healthy pair (alpha, w) is scaled by the largest s <= 1 that
   fits (a quadratic in s). The ramp down of a left turn needs a right moment of at most
   m33 |alpha_min| (the damping helps), which the right direction's fit covers, and vice versa.
   Losing thrust on the left weakens right turns (they need T_l > T_r) - and left turns as well
   when the left thruster cannot keep the surge force.

The scale factors are 1 for a healthy vessel (every margin fits), whose limits are vessel.yaml's
exactly. A fault that leaves no forward thrust (F_up <= 0, e.g. a dead thruster: a straight
course needs both), or less than MIN_SCALE of a healthy limit, leaves nothing to plan with:
PlanningError(UNCONTROLLABLE).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from usv_core.faults import FaultState
from usv_core.planning.errors import PlannerStatus, PlanningError
from usv_core.planning.kinodynamic_model import KinodynamicLimits
from usv_core.vessel import VesselConfig

#: Below this fraction of a healthy limit (speed, or a direction's turn) the vessel counts as
#: uncontrollable: plans at 1 % of the healthy speed are not a mission any more.
MIN_SCALE = 0.01


@dataclasses.dataclass(frozen=True)
class DerivedLimits:
    """The limits of a vessel condition and the numbers they were derived from."""

    limits: KinodynamicLimits
    faults: FaultState
    thrust_lower: tuple[float, float]   # N, delivered-thrust bounds (left, right)
    thrust_upper: tuple[float, float]
    speed_scale: float                  # s_v: v_max and a_max relative to the healthy ones
    left_scale: float                   # s of left turns: w_max and alpha_max relative to healthy
    right_scale: float                  # s of right turns: -w_min and -alpha_min
    moment_left: float                  # N m, M_L: the least left yaw moment over [0, v_max]
    moment_right: float                 # N m, M_R likewise to the right


def derive_limits(vessel: VesselConfig, faults: FaultState | None = None,
                  cruise_speed: float = 0.0) -> DerivedLimits:
    """The planning limits of `vessel` with `faults` (None or none: healthy), the planners'
    cruise speed capped by the derived v_max (0 = v_max). PlanningError(UNCONTROLLABLE) when the
    faults leave no controlled forward motion."""
    faults = faults or FaultState()
    healthy = vessel.planning
    p, arm = vessel.nominal_model, vessel.thrusters.arm
    lo, hi = faults.bounds(vessel.thrusters)
    lam = faults.effectiveness()
    lo, hi = lo * lam, hi * lam                       # delivered-thrust bounds (N)
    f_up, f_dn = 2.0 * float(hi.min()), 2.0 * float(lo.max())
    if f_up <= 0.0:
        raise PlanningError(PlannerStatus.UNCONTROLLABLE,
                            f"{faults.describe()}: no forward thrust on a straight course (the weaker "
                            f"thruster delivers at most {hi.min():g} N), nothing to plan with")
    # 1. straight ahead: m11 a s + d11(s v) s v <= F_up
    s_v = _largest_scale(-p.Xuu * healthy.v_max ** 2, p.m11 * healthy.a_max - p.Xu * healthy.v_max, f_up)
    if s_v < MIN_SCALE:
        raise PlanningError(PlannerStatus.UNCONTROLLABLE,
                            f"{faults.describe()}: {s_v * healthy.v_max:.3g} m/s at most on a straight course "
                            f"(< {MIN_SCALE:g} of the healthy {healthy.v_max:g} m/s), nothing to plan with")
    v_max, a_max = s_v * healthy.v_max, s_v * healthy.a_max
    a_min = max(healthy.a_min, f_dn / p.m11)
    # 2. turning at any speed up to v_max: m33 alpha s + d33(s w) s w <= M per direction
    tau_u = -(p.Xu + p.Xuu * v_max) * v_max
    moment_left = arm * min(2.0 * hi[1] - tau_u, -2.0 * lo[0])
    moment_right = arm * min(2.0 * hi[0] - tau_u, -2.0 * lo[1])
    s_left = _largest_scale(-p.Nrr * healthy.w_max ** 2, p.m33 * healthy.alpha_max - p.Nr * healthy.w_max,
                            moment_left)
    s_right = _largest_scale(-p.Nrr * healthy.w_max ** 2, p.m33 * -healthy.alpha_min - p.Nr * healthy.w_max,
                             moment_right)
    if min(s_left, s_right) < MIN_SCALE:
        side = "left" if s_left < MIN_SCALE else "right"
        raise PlanningError(PlannerStatus.UNCONTROLLABLE,
                            f"{faults.describe()}: no yaw moment left to turn {side} at speeds up to "
                            f"{v_max:.3f} m/s")
    cruise = float(cruise_speed) if cruise_speed else v_max
    limits = KinodynamicLimits(v_max=v_max, w_max=s_left * healthy.w_max, a_min=a_min, a_max=a_max,
                               alpha_min=s_right * healthy.alpha_min, alpha_max=s_left * healthy.alpha_max,
                               cruise_speed=min(cruise, v_max), w_min=-s_right * healthy.w_max)
    return DerivedLimits(limits, faults, (float(lo[0]), float(lo[1])), (float(hi[0]), float(hi[1])),
                         s_v, s_left, s_right, float(moment_left), float(moment_right))


def degraded_limits(vessel: VesselConfig, faults: FaultState | None = None,
                    cruise_speed: float = 0.0) -> KinodynamicLimits:
    """derive_limits(...).limits."""
    return derive_limits(vessel, faults, cruise_speed).limits


def _largest_scale(quadratic: float, linear: float, budget: float) -> float:
    """The largest s in [0, 1] with quadratic s^2 + linear s <= budget (both coefficients >= 0)."""
    if budget <= 0.0:
        return 0.0
    if quadratic == 0.0:
        root = budget / linear if linear > 0.0 else math.inf
    else:
        root = (-linear + math.sqrt(linear * linear + 4.0 * quadratic * budget)) / (2.0 * quadratic)
    return float(np.clip(root, 0.0, 1.0))
