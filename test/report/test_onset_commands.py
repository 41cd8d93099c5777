"""The onset command metrics: a thruster reversing within the window after the fault."""
import numpy as np
import pytest

from usv_core.faults import FaultKind, FaultState, Thruster, ThrusterFault
from usv_core.report.evaluation import ONSET_WINDOW_S, onset_command_metrics


def commands(dip_at: float, dip_to: float) -> np.ndarray:
    """10 Hz cruise commands (36 N each) from 0 to 200 s, the left one at `dip_to` N at t = dip_at s."""
    t = np.round(np.arange(0.0, 200.0, 0.1), 6)
    cmd = np.column_stack([t, np.full_like(t, 36.0), np.full_like(t, 36.0)])
    cmd[np.isclose(t, dip_at), 1] = dip_to
    return cmd


def test_a_negative_command_in_the_window_after_the_fault_is_a_reversal():
    m = onset_command_metrics(commands(103.0, -5.0), 100.0)
    assert m["thrust_reversal_after_fault"] is True
    assert m["min_cmd_after_fault_n"] == -5.0 and m["max_cmd_after_fault_n"] == 36.0
    assert m["cmd_variation_after_fault_n"] == pytest.approx(2 * 41.0)
    assert m["min_cmd_before_fault_n"] == 36.0


@pytest.mark.parametrize("dip_at", [99.0, 100.0 + ONSET_WINDOW_S + 1.0])
def test_a_negative_command_outside_the_window_is_not(dip_at):
    m = onset_command_metrics(commands(dip_at, -5.0), 100.0)
    assert m["thrust_reversal_after_fault"] is False and m["min_cmd_after_fault_n"] == 36.0
    assert m["cmd_variation_after_fault_n"] == 0.0
    assert m["min_cmd_before_fault_n"] == (-5.0 if dip_at < 100.0 else 36.0)


def test_no_fault_or_no_commands_gives_none():
    assert set(onset_command_metrics(commands(50.0, 0.0), None).values()) == {None}
    assert set(onset_command_metrics(np.zeros((0, 3)), 100.0).values()) == {None}


def left_fault(lam: float) -> FaultState:
    return FaultState().with_fault(ThrusterFault(Thruster.LEFT, FaultKind.PROPORTIONAL, lam))


@pytest.mark.parametrize("side, faulted, healthy", [(1, True, False), (2, False, True)])
def test_the_reversal_is_split_by_the_side_of_the_fault(side, faulted, healthy):
    cmd = commands(103.0, 36.0)
    cmd[np.isclose(cmd[:, 0], 104.0), side] = -5.0       # column 1: left (faulted), 2: right
    m = onset_command_metrics(cmd, 100.0, left_fault(0.0))
    assert m["thrust_reversal_after_fault"] is True
    assert m["reversal_faulted_after_fault"] is faulted and m["reversal_healthy_after_fault"] is healthy


def test_without_a_reversal_neither_side_reverses_and_without_the_faults_no_split():
    m = onset_command_metrics(commands(103.0, 10.0), 100.0, left_fault(0.5))
    assert m["reversal_faulted_after_fault"] is False and m["reversal_healthy_after_fault"] is False
    m = onset_command_metrics(commands(103.0, -5.0), 100.0)
    assert m["thrust_reversal_after_fault"] is True and m["reversal_faulted_after_fault"] is None
