"""smarttire: tyre states from an in-tyre tri-axial accelerometer.

The top level is kept light (numpy only): file formats, pandas and the command
line are imported when first used.

>>> import smarttire
>>> sorted(smarttire.__all__)
['DataError', 'Recording', '__version__', 'read', 'write']
"""

from smarttire.errors import DataError
from smarttire.io import read, write
from smarttire.recording import Recording

__version__ = "0.1.0"

__all__ = ["DataError", "Recording", "__version__", "read", "write"]
