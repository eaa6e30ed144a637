"""A radial axis read the other way round is named, not taken for a slow wheel."""

import numpy as np
import pytest
from click.testing import CliRunner

from smarttire import io, sample_data
from smarttire.cli import main
from smarttire.constants import G
from smarttire.errors import MissingInputError
from smarttire.pipeline import calibrate, estimate, radial_sign_note
from smarttire.simulate import simulate_drive

HINT = "reads the other way round"


@pytest.fixture(scope="module")
def drive():
    return simulate_drive("straight", seed=51, duration=3.0)


def _inverted(rec):
    return rec.with_channels("radial inverted", acc_radial=-rec["acc_radial"])


def test_the_note_speaks_only_below_minus_two_g():
    assert radial_sign_note(-20.0 * G).startswith(". acc_radial averages -20.0 g")
    assert HINT in radial_sign_note(-20.0 * G)
    for mean in (-1.0 * G, 0.0, 1.0 * G, 30.0 * G, float("nan")):
        assert radial_sign_note(mean) == ""


def test_an_inverted_drive_is_named_and_the_channel_map_mends_it(tmp_path, drive, small_model,
                                                                small_model_file):
    result = estimate(_inverted(drive), small_model)
    assert len(result.table) == 0
    assert HINT in result.warnings[0] and "invert = true" in result.warnings[0]
    # the file read through a map that inverts it again gives the drive's own table
    path = tmp_path / "inverted.parquet"
    io.write(_inverted(drive), path)
    chan = tmp_path / "map.toml"
    chan.write_text("keep_unmapped = true\n"
                    "[channels.acc_radial]\nsource = \"acc_radial\"\ninvert = true\n")
    mended = estimate(io.read(path, chan), small_model).table
    np.testing.assert_array_equal(mended["load"], estimate(drive, small_model).table["load"])
    # the command (block by block) says it too, on standard error
    out = CliRunner().invoke(main, ["estimate", str(path), "-m", str(small_model_file), "-o",
                                    str(tmp_path / "t.csv")])
    assert out.exit_code == 0
    assert HINT in out.output


def test_a_slow_wheel_gets_no_such_note(small_model):
    crawl = simulate_drive("straight", seed=52, duration=3.0, speed=2.0)
    result = estimate(crawl, small_model)
    assert len(result.table) == 0
    assert HINT not in result.warnings[0]


def test_an_inverted_campaign_is_refused_with_the_note():
    campaign = [_inverted(r) for r in sample_data.campaign()[:3]]
    with pytest.raises(MissingInputError, match="no complete revolution in any of the "
                                                "campaign's 3 recording") as err:
        calibrate(campaign)
    assert HINT in str(err.value)


def test_a_stream_says_it_once_and_its_status_carries_the_level(drive, small_model):
    from smarttire.streaming import StreamingEstimator

    rec = _inverted(drive)
    se = StreamingEstimator(small_model, rec.sample_rate, rec.metadata)
    said, status = [], []
    for i in range(0, rec.n_samples, 1000):
        assert not se.push({k: v[i:i + 1000] for k, v in rec.channels.items()})
        said += se.pop_messages()
        status += se.pop_status()
    assert len([m for m in said if HINT in m]) == 1
    assert status and all(s["radial_level"] < -2.0 * G for s in status)
