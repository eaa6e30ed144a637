"""Shared fixtures: a small simulated campaign and the model calibrated on it.

Both are made once per test session (the simulator is seeded, so they are the
same every run) and kept in pytest's temporary folder.
"""

from __future__ import annotations

import os

import pytest

# numexpr (imported by pandas) logs "NumExpr defaulting to N threads" when its
# thread count is not configured; this configures it as it defaults (one thread a
# core), for the tests and the commands they start.
os.environ.setdefault("NUMEXPR_MAX_THREADS", str(os.cpu_count() or 1))
os.environ.setdefault("NUMEXPR_NUM_THREADS", os.environ["NUMEXPR_MAX_THREADS"])


@pytest.fixture(scope="session")
def small_campaign(tmp_path_factory):
    """Folder of the simulator's small design (15 recordings)."""
    from smarttire.simulate import write_campaign

    folder = tmp_path_factory.mktemp("campaign")
    write_campaign(folder, seed=0, design="small")
    return folder


@pytest.fixture(scope="session")
def small_model(small_campaign):
    """The model calibrated on :func:`small_campaign`."""
    from smarttire.pipeline import calibrate

    return calibrate([small_campaign])


@pytest.fixture(scope="session")
def small_model_file(small_model, tmp_path_factory):
    """:func:`small_model` saved as a model file."""
    path = tmp_path_factory.mktemp("model") / "model.json"
    small_model.save(path)
    return path
