"""The onset command metrics: a thruster reversing within the window after the fault."""
import numpy as np
import pytest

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
