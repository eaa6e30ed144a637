"""smarttire: tyre states from an in-tyre tri-axial accelerometer."""

__version__ = "0.1.0"
