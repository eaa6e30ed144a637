"""Estimators that track tyre states over revolutions (RLS; later Kalman and Table 1)."""

from smarttire.estimators.rls import LoadTracker, RecursiveLeastSquares

__all__ = ["LoadTracker", "RecursiveLeastSquares"]
