"""The fault estimator's metrics of one run (usv_core.report.estimation) on made-up announcements:
the delay from the onset or from the first command above a cap, isolation, the errors 10 s on,
false alarms and their exposure, the recovery delay; none of it without estimates."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from usv_core.faults import FaultKind, FaultState, Thruster, ThrusterFault
from usv_core.report.estimation import estimator_metrics
from usv_core.report.rundata import FaultEvent, RunData

L, R = Thruster.LEFT, Thruster.RIGHT


def state(*faults) -> FaultState:
    s = FaultState()
    for thruster, kind, value in faults:
        s = s.with_fault(ThrusterFault(thruster, kind, effectiveness=value) if kind is FaultKind.PROPORTIONAL
                         else ThrusterFault(thruster, kind, max_thrust=value))
    return s


def run(truth, estimates, right_command=lambda t: 38.0, duration=80.0) -> RunData:
    t = np.round(np.arange(0.0, duration + 1e-9, 0.1), 9)
    odom = np.column_stack([t, np.zeros((len(t), 6))])
    cmd = np.column_stack([t[:-1], np.full(len(t) - 1, 38.0), [right_command(x) for x in t[:-1]]])
    return RunData(run_dir=Path("x"), manifest={"fault_source": "estimated"}, params={}, plan=None, odom=odom,
                   cmd=cmd, actual=cmd.copy(), collision=np.zeros((0, 4)), status=np.zeros((0, 6)),
                   faults=[FaultEvent(a, s) for a, s in truth], path_xy=None, path_t=None, chart=None,
                   estimates=[FaultEvent(a, s) for a, s in estimates])


def test_a_proportional_fault_detected_isolated_and_estimated():
    m = estimator_metrics(run([(0.0, FaultState()), (40.5, state((R, FaultKind.PROPORTIONAL, 0.5)))],
                              [(0.0, FaultState()), (40.7, state((R, FaultKind.LIMITING, 19.0))),
                               (40.8, state((R, FaultKind.PROPORTIONAL, 0.52)))]), warmup=20.0)
    assert m["est_reference_s"] == 40.5 and m["est_detection_s"] == 40.7
    assert m["est_detection_delay_s"] == pytest.approx(0.2) and m["est_isolation_correct"] is True
    assert m["est_kind_10s"] == "proportional" and m["est_lambda_error_10s"] == pytest.approx(0.02)
    assert m["est_false_alarms"] == 0 and m["est_healthy_time_s"] == pytest.approx(20.5)
    assert m["est_recovery_delay_s"] is None and m["fault_source"] == "estimated"


def test_an_estimate_on_the_other_thruster_is_not_isolated():
    m = estimator_metrics(run([(0.0, FaultState()), (40.5, state((L, FaultKind.LIMITING, 30.0)))],
                              [(0.0, FaultState()), (41.0, state((R, FaultKind.LIMITING, 31.0)))]), 20.0)
    assert m["est_reference_s"] == 40.5                   # the left command (38 N) binds from the onset
    assert m["est_detection_delay_s"] == pytest.approx(0.5) and m["est_isolation_correct"] is False
    assert m["est_kind_10s"] == "none" and m["est_tmax_error_10s"] is None


def test_a_cap_that_never_binds_has_nothing_to_detect():
    m = estimator_metrics(run([(0.0, FaultState()), (40.5, state((R, FaultKind.LIMITING, 50.0)))],
                              [(0.0, FaultState())]), 20.0)
    assert m["est_reference_s"] is None and m["est_detection_s"] is None and m["est_kind_10s"] is None


def test_a_cap_reference_is_its_first_binding_command():
    command = lambda t: 25.0 if t < 50.0 else 45.0   # noqa: E731 - the right cap binds from 50 s
    m = estimator_metrics(run([(0.0, FaultState()), (40.5, state((R, FaultKind.LIMITING, 30.0)))],
                              [(0.0, FaultState()), (50.2, state((R, FaultKind.LIMITING, 30.5))),
                               (52.0, state((R, FaultKind.LIMITING, 29.0)))], right_command=command), 20.0)
    assert m["est_reference_s"] == pytest.approx(50.0) and m["est_detection_delay_s"] == pytest.approx(0.2)
    assert m["est_kind_10s"] == "limiting" and m["est_tmax_error_10s"] == pytest.approx(1.0)
    assert m["est_lambda_error_10s"] is None


def test_false_alarms_and_a_recovery():
    m = estimator_metrics(run([(0.0, FaultState()), (40.5, state((L, FaultKind.PROPORTIONAL, 0.5))),
                               (60.5, FaultState())],
                              [(0.0, FaultState()), (30.0, state((R, FaultKind.PROPORTIONAL, 0.9))),
                               (31.0, FaultState()), (40.7, state((L, FaultKind.PROPORTIONAL, 0.5))),
                               (61.2, FaultState())]), 20.0)
    assert m["est_false_alarms"] == 1 and m["est_first_false_alarm_s"] == 30.0
    assert m["est_recovery_delay_s"] == pytest.approx(0.7)
    assert m["est_healthy_time_s"] == pytest.approx(20.5 + 19.5)   # (20, 40.5) and (60.5, 80)


def test_no_metrics_without_estimates():
    assert estimator_metrics(run([(0.0, FaultState())], []), 20.0) == {}
