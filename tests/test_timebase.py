"""What the time column means (smarttire.timebase): jitter, a lying rate, no rate.

Each case was silent before: jitter of ±0.3 samples left 17 of 78 revolutions,
a clock 1 % slow or a sidecar declaring twice the rate gave no word, and a
Parquet file without metadata was estimated at an inferred rate unannounced.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from smarttire import Recording, read, write
from smarttire.cli import main
from smarttire.timebase import (
    JITTER_TOLERANCE,
    check_time,
    rate_from_steps,
    rate_mismatch,
    regularise,
)


@settings(max_examples=40, deadline=None)
@given(jitter=st.floats(0.02, JITTER_TOLERANCE - 0.03), seed=st.integers(0, 2**16),
       rate=st.sampled_from([1e3, 1e4, 5e4]), gap=st.integers(0, 3))
def test_jitter_up_to_045_samples_is_put_back_on_the_grid(jitter, seed, rate, gap) -> None:
    rng = np.random.default_rng(seed)
    index = np.arange(3000, dtype=np.float64)
    index[1500:] += gap  # dropped frames stay a gap
    grid = 12.5 + index / rate
    noise = rng.uniform(-jitter, jitter, grid.size)
    noise[0], noise[1] = jitter * 0.99, -jitter * 0.99  # the scatter is reached
    stamps = grid + noise / rate
    fixed, scatter = regularise(stamps, rate)
    # never moved by more than the tolerance
    assert np.max(np.abs(fixed - stamps)) * rate <= JITTER_TOLERANCE
    if gap and fixed is stamps:  # a dropped frame the jitter hides: left as it is
        assert scatter > JITTER_TOLERANCE
        return
    assert scatter == pytest.approx(jitter, abs=0.05)
    # back on the grid, to a small part of a sample (the line's own error, which is
    # why the jitter drawn stays 0.03 below the tolerance)
    assert np.max(np.abs(fixed - grid)) * rate < 0.05
    steps = np.diff(fixed) * rate
    assert np.all(np.abs(steps[steps < 1.5] - 1.0) < 1e-3)
    assert (steps > 1.5).sum() == (1 if gap else 0)


def test_stamps_already_on_the_grid_are_untouched() -> None:
    t = np.arange(5000) * 1e-4
    fixed, _ = regularise(t, 1e4)
    assert fixed is t
    assert check_time(t, 1e4).notes == []


def test_a_median_of_jittered_steps_does_not_fool_the_rate() -> None:
    steps = np.array([0.7, 1.3] * 20 + [1.3]) * 1e-4
    assert rate_from_steps(steps) == pytest.approx(10000.0, rel=0.02)
    assert np.median(steps) == pytest.approx(1.3e-4)  # what fooled it


@pytest.mark.parametrize(("factor", "percent"), [(1.01, "1.0 %"), (0.99, "1.0 %"),
                                                  (2.0, "50.0 %"), (1.004, None)])
def test_the_declared_rate_is_checked_against_the_stamps(factor, percent) -> None:
    t = np.arange(4000) / 1e4 * factor
    message = rate_mismatch(t, 1e4)
    if percent is None:
        assert message is None
    else:
        assert message is not None and f"{percent} from the declared 10000 Hz" in message


@pytest.fixture(scope="module")
def drive() -> Recording:
    from smarttire.simulate import simulate_drive

    return simulate_drive("straight", seed=5, duration=4.0)


def _estimate(path: Path, model: Path) -> tuple[int, str]:
    result = CliRunner().invoke(main, ["estimate", str(path), "-m", str(model), "-o",
                                       str(path.with_suffix(".table.csv"))])
    assert result.exit_code == 0, result.output
    import pandas as pd

    table = pd.read_csv(path.with_suffix(".table.csv"), keep_default_na=False)
    return int((table["flags"] == "").sum()), result.stderr


@pytest.mark.parametrize("jitter", [0.3, 0.35, 0.44])
def test_a_jittered_drive_keeps_its_revolutions(drive, tmp_path, small_model_file, jitter):
    rng = np.random.default_rng(1)
    t = drive.time + rng.uniform(-jitter, jitter, drive.n_samples) / drive.sample_rate
    path = write(Recording({**drive.channels, "time": t}, drive.sample_rate, drive.metadata),
                 tmp_path / "jittered.parquet")
    clean, stderr = _estimate(path, small_model_file)
    reference, _ = _estimate(write(drive, tmp_path / "clean.parquet"), small_model_file)
    assert clean == reference >= 20
    assert "time stamps regularised: they scattered by up to" in stderr
    assert read(path).history[-1].startswith("time stamps regularised")


def test_jitter_beyond_the_tolerance_is_named(drive, tmp_path, small_model_file) -> None:
    rng = np.random.default_rng(2)
    t = drive.time + rng.uniform(-0.49, 0.49, drive.n_samples) / drive.sample_rate
    path = write(Recording({**drive.channels, "time": t}, drive.sample_rate, drive.metadata),
                 tmp_path / "jittered.parquet")
    _, stderr = _estimate(path, small_model_file)
    assert "more than 0.45 from a regular grid: left as they are" in stderr


@pytest.mark.parametrize(("factor", "text"), [(1.01, "1.0 % from the declared 10000 Hz"),
                                              (2.0, "50.0 % from the declared 10000 Hz")])
def test_a_rate_that_lies_is_a_warning(drive, tmp_path, small_model_file, factor, text):
    rec = Recording({**drive.channels, "time": drive.time * factor}, drive.sample_rate,
                    drive.metadata)
    _, stderr = _estimate(write(rec, tmp_path / "slow.csv"), small_model_file)
    assert text in stderr


def test_an_inferred_rate_is_announced(drive, tmp_path, small_model_file) -> None:
    frame = drive.to_dataframe()
    frame.attrs = {}
    frame.to_parquet(tmp_path / "plain.parquet")
    _, stderr = _estimate(tmp_path / "plain.parquet", small_model_file)
    lines = [line for line in stderr.splitlines() if "sample_rate inferred" in line]
    assert len(lines) == 1 and "10000 Hz from the median time step" in lines[0]


@settings(max_examples=30, deadline=None)
@given(jitter=st.floats(0.0, 0.44), seed=st.integers(0, 2**16),
       offset=st.sampled_from([0.0, 12.5, 1.7e9]),
       gap=st.one_of(st.just(0), st.integers(3, 40)))
def test_the_line_fit_is_least_squares(jitter, seed, offset, gap) -> None:
    """The stretches' lines and scatter (computed with closed forms and few
    temporaries) are those of a plain least-squares fit of each stretch."""
    rate = 1e4
    rng = np.random.default_rng(seed)
    index = np.arange(2000, dtype=np.float64)
    index[1200:] += gap  # a step of more than 1.9 samples starts a new stretch
    stamps = offset + (index + rng.uniform(-jitter, jitter, index.size)) / rate
    fixed, scatter = regularise(stamps, rate)
    cuts = [0, 1200, 2000] if gap else [0, 2000]  # steps within 1 ± 0.88 samples
    expected = 0.0
    lines = []
    for lo, hi in itertools.pairwise(cuts):
        k = np.arange(hi - lo, dtype=np.float64)
        b, a = np.polyfit(k, stamps[lo:hi] - offset, 1)
        lines.append(offset + a + b * k)
        expected = max(expected, float(np.max(np.abs(stamps[lo:hi] - offset - a - b * k))) / b)
    # The stamps themselves have a precision of 2.4e-7 s at an epoch offset (one ulp,
    # 0.0024 samples); the two fits round differently by a few ulps (3 seen), so
    # allow 8 there (0.02 samples, against a jitter tolerance of 0.45).
    tol = 1e-6 if offset < 1e6 else 2e-2
    assert scatter == pytest.approx(expected, abs=tol)
    if fixed is not stamps:
        assert np.max(np.abs(fixed - np.concatenate(lines))) * rate < tol
