"""FaultTimeline: announced faults act from their announced time; the newest announcement wins."""
from usv_core.faults import FaultKind, FaultState, FaultTimeline, Thruster, ThrusterFault

HALF_RIGHT = FaultState().with_fault(ThrusterFault(Thruster.RIGHT, FaultKind.PROPORTIONAL, effectiveness=0.5))
CAPPED_LEFT = FaultState().with_fault(ThrusterFault(Thruster.LEFT, FaultKind.LIMITING, max_thrust=40.0))


def test_healthy_until_the_announced_time_then_faulty():
    tl = FaultTimeline()
    tl.announce(5_000, HALF_RIGHT)
    assert tl.state_at(4_999) == FaultState()
    assert tl.state_at(5_000) == HALF_RIGHT
    assert tl.state_at(9_000) == HALF_RIGHT


def test_a_late_announcement_applies_at_once_and_stamp_zero_means_now():
    tl = FaultTimeline()
    assert tl.state_at(10_000) == FaultState()
    tl.announce(5_000, HALF_RIGHT)           # arrived after its time
    assert tl.state_at(10_100) == HALF_RIGHT
    tl.announce(0, FaultState())             # "healthy from now on"
    assert tl.state_at(10_200) == FaultState()


def test_the_newest_announcement_replaces_later_ones():
    tl = FaultTimeline()
    tl.announce(8_000, HALF_RIGHT)
    tl.announce(6_000, CAPPED_LEFT)          # newer news, due earlier: HALF_RIGHT is superseded
    assert tl.state_at(7_000) == CAPPED_LEFT
    assert tl.state_at(9_000) == CAPPED_LEFT
    tl.announce(12_000, FaultState())
    assert tl.state_at(11_999) == CAPPED_LEFT and tl.state_at(12_000) == FaultState()
    assert len(tl.pending) == 1
