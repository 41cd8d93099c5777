"""usv_core.planning.KinodynamicLimits <-> usv_interfaces/PlanningLimits."""
from __future__ import annotations

from usv_core.planning.kinodynamic_model import KinodynamicLimits
from usv_interfaces.msg import PlanningLimits


def limits_message(limits: KinodynamicLimits) -> PlanningLimits:
    return PlanningLimits(v_max=limits.v_max, a_min=limits.a_min, a_max=limits.a_max, w_min=limits.w_min,
                          w_max=limits.w_max, alpha_min=limits.alpha_min, alpha_max=limits.alpha_max,
                          cruise_speed=limits.cruise_speed)


def limits_of_message(msg: PlanningLimits) -> KinodynamicLimits | None:
    """The limits a response carries (None when it carries none: v_max = 0)."""
    if msg.v_max <= 0.0:
        return None
    return KinodynamicLimits(v_max=msg.v_max, w_max=msg.w_max, a_min=msg.a_min, a_max=msg.a_max,
                             alpha_min=msg.alpha_min, alpha_max=msg.alpha_max, cruise_speed=msg.cruise_speed,
                             w_min=msg.w_min)
