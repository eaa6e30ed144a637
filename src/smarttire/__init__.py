"""smarttire: tyre states from an in-tyre tri-axial accelerometer.

The top level is kept light: ``import smarttire`` imports nothing;
:class:`DataError`, :func:`read`, :func:`write` and :class:`Recording`
(with numpy) are imported when first used, file formats, pandas and the
command line later still. So the ``smarttire`` program installs its SIGINT
handling (:mod:`smarttire.interrupt`) before numpy is imported.

>>> import smarttire
>>> sorted(smarttire.__all__)
['DataError', 'Recording', '__version__', 'read', 'write']
"""

TYPE_CHECKING = False
if TYPE_CHECKING:
    from smarttire.errors import DataError
    from smarttire.io import read, write
    from smarttire.recording import Recording

__version__ = "0.1.0"

__all__ = ["DataError", "Recording", "__version__", "read", "write"]

#: The names imported on first use, and their module.
_LAZY = {"DataError": "smarttire.errors", "read": "smarttire.io", "write": "smarttire.io",
         "Recording": "smarttire.recording"}


def __getattr__(name: str) -> object:
    import importlib

    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    if name in ("io", "recording"):  # ``import smarttire; smarttire.io``, as before
        return importlib.import_module(f"smarttire.{name}")
    raise AttributeError(f"module 'smarttire' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
