"""Tracking metrics on synthetic runs with known answers."""
from __future__ import annotations

import math

import numpy as np
import pytest

from usv_core.control.reference import PolylinePath, StraightLine
from usv_core.metrics import path_errors, tracking_metrics

LINE = StraightLine([0.0, 0.0], 0.0)


def test_before_and_after_windows():
    t = np.arange(0.0, 20.0, 0.1)
    y = np.where(t < 10.0, 0.1, -0.4)         # 0.1 m left before the fault, 0.4 m right after
    y[t < 2.0] = 5.0                          # the initial approach
    yaw = np.where(t < 10.0, 0.0, -0.2)
    m = tracking_metrics(t, np.column_stack([0.8 * t, y]), yaw, LINE, fault_time=10.0, before_start=2.0)
    assert m.rms_ct_before == pytest.approx(0.1) and m.max_ct_before == pytest.approx(0.1)
    assert m.rms_ct_after == pytest.approx(0.4) and m.max_ct_after == pytest.approx(0.4)
    assert m.rms_yaw_after == pytest.approx(0.2) and m.max_yaw_after == pytest.approx(0.2)
    assert m.yaw_deviation_after == pytest.approx(0.0)  # constant yaw after the onset
    assert m.final_ct == pytest.approx(0.4)
    whole = tracking_metrics(t, np.column_stack([0.8 * t, y]), yaw, LINE, fault_time=10.0)
    assert whole.max_ct_before == pytest.approx(5.0)


def test_yaw_deviation_after_the_fault_is_the_course_change():
    t = np.arange(0.0, 10.0, 0.1)
    yaw = np.where(t < 5.0, 0.0, 0.3 * np.sin(t - 5.0))
    m = tracking_metrics(t, np.column_stack([t, np.zeros_like(t)]), yaw, LINE, fault_time=5.0)
    assert m.yaw_deviation_after == pytest.approx(0.3, abs=1e-3)


def test_no_fault_leaves_the_after_window_empty():
    t = np.arange(0.0, 5.0, 0.1)
    m = tracking_metrics(t, np.column_stack([t, 0.2 * np.ones_like(t)]), np.zeros_like(t), LINE)
    assert m.rms_ct_before == pytest.approx(0.2)
    assert math.isnan(m.rms_ct_after) and math.isnan(m.fault_time)


def test_errors_along_a_polyline_and_yaw_wrap():
    path = PolylinePath([[0, 0], [10, 0], [10, 10]])
    ct, dev, s = path_errors([[5, 1], [11, 5]], [0.1, math.pi / 2 + 2 * math.pi], path)
    np.testing.assert_allclose(ct, [1.0, -1.0])
    np.testing.assert_allclose(dev, [0.1, 0.0], atol=1e-12)
    np.testing.assert_allclose(s, [5.0, 15.0])


def test_mismatched_inputs_are_refused():
    with pytest.raises(ValueError, match="same number"):
        tracking_metrics([0.0, 0.1], [[0, 0]], [0.0, 0.0], LINE)
    with pytest.raises(ValueError, match="no samples"):
        tracking_metrics([], np.zeros((0, 2)), [], LINE)
