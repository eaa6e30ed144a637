"""Estimators that track tyre states over revolutions (RLS; later Kalman and Table 1)."""

from smarttire.estimators.rls import LoadTracker, RecursiveLeastSquares, TreadAwareLoadEstimator

__all__ = ["LoadTracker", "RecursiveLeastSquares", "TreadAwareLoadEstimator"]
