"""Thruster fault detection, isolation and estimation from odometry and the commanded thrust only.

Method: residual generation on the nominal model with an online calibration (`residual`), a
per-thruster CUSUM change detector with a GLR-style decision between the healthy, proportional
and limiting models on the samples since the change (`monitor`), and the pairing of the inputs,
the freezing of the calibration and the announcements (`estimator`). Why this method and not a
multiple-model filter or recursive least squares alone: docs/fault_estimation.md.
"""
from usv_core.fault_estimation.estimator import EstimatorStep, FaultEstimator, FaultEstimatorConfig

__all__ = ["EstimatorStep", "FaultEstimator", "FaultEstimatorConfig"]
