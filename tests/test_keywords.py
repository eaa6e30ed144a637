"""No public function swallows an unknown keyword (python-control's kwargs test).

Every public function and method of the package that takes ``**kwargs`` is
listed here with a call that passes a misspelt (or, for the data mappings
``with_columns``/``with_channels``, a malformed) keyword; each must raise, so
a typo is never silently ignored. A new one that is not listed fails the
first test until it is.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import numpy as np
import pytest

import smarttire

#: (qualified name, a call with an unknown keyword that must raise)
CHECKED = {
    "smarttire.estimators.base.create":
        lambda: smarttire.estimators.base.create("deflection_rls", no_such_option=1),
    "smarttire.estimators.base.Estimator.set_params":
        lambda: smarttire.estimators.base.create("deflection_rls").set_params(nope=1),
    "smarttire.simulate.scenarios.simulate_drive":
        lambda: smarttire.simulate.scenarios.simulate_drive("straight", duration=0.2, lod=1.0),
    "smarttire.features.RevolutionData.with_columns":  # a column of another length
        lambda: smarttire.features.RevolutionData({"a": np.zeros(3)}).with_columns(
            b=np.zeros(2)),
    "smarttire.recording.Recording.with_channels":  # a channel of another length
        lambda: _recording().with_channels("step", extra=np.zeros(3)),
}
#: Not options: wrappers that pass keywords on to a function that checks them
#: (click's), and typing protocols (their __init__ is never called).
PASS_THROUGH = {"smarttire.cli.SmarttireGroup.__init__", "smarttire.cli.main",
                "smarttire.io.formats.FormatModule.__init__",
                "smarttire.report.sections.RecordingResult.__init__"}


def _recording():
    from smarttire.recording import Recording

    return Recording({"time": np.arange(4) / 1000.0, "acc_radial": np.zeros(4),
                      "acc_tangential": np.zeros(4)}, 1000.0, {})


def _functions_with_var_keyword():
    for info in pkgutil.walk_packages(smarttire.__path__, "smarttire."):
        module = importlib.import_module(info.name)
        for name, obj in vars(module).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
                continue
            members = [(name, obj)]
            if inspect.isclass(obj):
                members = [(f"{name}.{m}", f) for m, f in vars(obj).items()
                           if callable(f) and (not m.startswith("_") or m == "__init__")]
            for qual, fn in members:
                fn = getattr(fn, "__func__", fn)
                try:
                    params = inspect.signature(fn).parameters.values()
                except (TypeError, ValueError):
                    continue
                if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params):
                    yield f"{module.__name__}.{qual}"


def test_every_function_that_takes_kwargs_is_checked():
    found = set(_functions_with_var_keyword())
    unchecked = found - set(CHECKED) - PASS_THROUGH
    assert not unchecked, f"public functions taking **kwargs without a check: {unchecked}"


@pytest.mark.parametrize("name", sorted(CHECKED))
def test_an_unknown_keyword_raises(name):
    with pytest.raises((TypeError, ValueError)):
        CHECKED[name]()
