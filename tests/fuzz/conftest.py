"""Good inputs for the fuzzing harness to break, made once per session, and its report.

``FUZZ_EXAMPLES`` (environment) sets the cases per entry point: a few in
``make test``, many in ``make fuzz``; ``FUZZ_REPORT`` names a JSON file for
the counts, written after each entry point's test (``"finished": false``
until the session ends, so a long run that is stopped still says where it got).
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from tests.fuzz import harness


@pytest.fixture(scope="session")
def seeds(tmp_path_factory, small_model_file: Path, small_campaign: Path) -> dict[str, bytes]:
    """The bytes of good inputs: recordings, sidecar, model, channel map, stream frames."""
    from smarttire.io import write
    from smarttire.simulate import simulate_drive

    folder = tmp_path_factory.mktemp("fuzz-seeds")
    rec = simulate_drive("straight", seed=3, duration=0.6, speed=11.1)
    write(rec, folder / "rec.parquet")
    write(rec, folder / "rec.csv")
    frames = np.column_stack([rec.time, rec.acc_radial, rec.acc_tangential, rec.acc_lateral,
                              rec.value("pressure")])
    lines = "".join(",".join(f"{x:.6g}" for x in row) + "\n" for row in frames)
    channel_map = (
        'sample_rate = 10000.0\n'
        '[channels.time]\nsource = "time"\nunit = "s"\n'
        '[channels.acc_radial]\nsource = "acc_radial"\nunit = "m/s^2"\n'
        '[channels.acc_tangential]\nsource = "acc_tangential"\n'
        '[channels]\nacc_lateral = "acc_lateral"\n'
        '[constants]\npressure = { value = 32.0, unit = "psi" }\n'
        '[tire]\nsize = "225/60R16"\nouter_radius = 0.338\n'
    )
    campaign = sorted(p for p in small_campaign.iterdir() if p.suffix == ".parquet")[:4]
    return {
        "parquet": (folder / "rec.parquet").read_bytes(),
        "csv": (folder / "rec.csv").read_bytes(),
        "sidecar": (folder / "rec.json").read_bytes(),
        "model": small_model_file.read_bytes(),
        "channel_map": channel_map.encode(),
        "stream_csv": lines.encode(),
        "stream_binary": frames[:, 1:].astype("<f4").tobytes(),
        **{f"campaign/{p.name}": p.read_bytes() for p in campaign},
    }


@pytest.fixture
def workdir(tmp_path_factory) -> Path:
    """A fresh folder for one test's cases."""
    path = tmp_path_factory.mktemp("fuzz")
    yield path
    shutil.rmtree(path, ignore_errors=True)


def _write_report(finished: bool) -> None:
    """The counts so far into ``FUZZ_REPORT`` (``finished`` False: after one
    entry point's test, so a long run that is stopped still says where it got)."""
    target = os.environ.get("FUZZ_REPORT")
    if not target or not harness.COUNTS["cases"]:
        return
    report = {**harness.COUNTS, "finished": finished, "bad": harness.BAD,
              "kinds": [[*kind, n] for kind, n in harness.KINDS.most_common()]}
    Path(target).write_text(json.dumps(report, indent=2) + "\n")


def pytest_runtest_teardown(item, nextitem) -> None:
    _write_report(finished=False)


def pytest_sessionfinish(session, exitstatus) -> None:
    _write_report(finished=True)
