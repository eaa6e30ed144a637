"""The angle grid's cells: each point the mean of the signal over its cell.

A revolution holds more samples than the grid has points, and what vibrates
faster than the grid's rate folds onto the lowest harmonics, which the double
integration amplifies most. The mean over a cell (a box one cell wide) has
its nulls on the multiples of the grid's rate: what would fold onto harmonic
``k`` is taken out in proportion to ``k/n``.
"""

import numpy as np
import pytest

from smarttire.features import AngleGrid, FeatureSettings, _CellMeans
from smarttire.revolutions import Revolutions

N = 256
FS = 20_000.0


def _steady(period=0.125, n_rev=3, start=0.05):
    start = start + period * np.arange(n_rev)
    nan = np.full(n_rev, np.nan)
    return Revolutions(start + period / 2, start, start + period, nan, nan,
                       np.zeros(n_rev, dtype=bool), start + period)


def test_a_tone_above_the_grid_rate_is_taken_out_not_folded():
    # A steady wheel: a tone at (n + 3)/T folds onto harmonic 3 when the grid
    # samples it at its points, and is nearly gone from the cells' means.
    revs = _steady()
    time = np.arange(int(0.5 * FS)) / FS
    tone = 5.0 * np.sin(2 * np.pi * (N + 3) / 0.125 * time + 0.3)
    points = AngleGrid(time, revs, N).displacement(tone, 1)
    cells = AngleGrid(time, revs, N, anti_alias=True).displacement(tone, 1)
    folded = np.abs(points).max()
    assert folded > 1e-6  # harmonic 3 of a 8 Hz revolution: a real displacement
    assert np.abs(cells).max() < 0.02 * folded  # sinc(1 + 3/256): about 3/256


def test_what_the_grid_resolves_is_kept():
    # A low harmonic (the deflection's part) passes the box nearly untouched:
    # harmonic k by sinc(k/n), 0.99997 at k = 2.
    revs = _steady()
    time = np.arange(int(0.5 * FS)) / FS
    slow = 3.0 * np.cos(2 * np.pi * 2 / 0.125 * (time - 0.05))
    points = AngleGrid(time, revs, N).displacement(slow, 1)
    cells = AngleGrid(time, revs, N, anti_alias=True).displacement(slow, 1)
    np.testing.assert_allclose(cells, points * np.sinc(2 / N), rtol=2e-3,
                               atol=2e-3 * np.abs(points).max())


def test_a_nan_sample_spoils_only_the_cells_it_touches():
    revs = _steady(n_rev=1)
    time = np.arange(int(0.3 * FS)) / FS
    x = np.sin(2 * np.pi * 40 * time)
    t = revs.start[:, None] + revs.period[:, None] * np.arange(N)[None, :] / N
    clean = _CellMeans(time, t.copy()).resample(x)
    k = int(np.searchsorted(time, t[0, 100]))  # a sample inside cell 100
    x_bad = x.copy()
    x_bad[k] = np.nan
    spoiled = _CellMeans(time, t.copy()).resample(x_bad)
    bad = np.flatnonzero(np.isnan(spoiled[0]))
    assert 100 in bad and bad.size <= 3
    keep = np.isfinite(spoiled[0])
    np.testing.assert_array_equal(spoiled[0][keep], clean[0][keep])


def test_a_block_of_the_recording_gives_the_same_cells():
    # Only the samples the cells cover are read: a stream's buffer gives the
    # whole recording's numbers, bit for bit.
    revs = _steady(n_rev=2, start=0.2)
    time = np.arange(int(0.6 * FS)) / FS
    x = np.random.default_rng(1).standard_normal(time.size)
    t = revs.start[:, None] + revs.period[:, None] * np.arange(N)[None, :] / N
    whole = _CellMeans(time, t.copy()).resample(x)
    sl = slice(3000, 10000)
    part = _CellMeans(time[sl], t.copy()).resample(x[sl])
    np.testing.assert_array_equal(part, whole)


def test_model_files_from_before_read_as_interpolated():
    assert FeatureSettings().anti_alias == 1
    assert FeatureSettings.from_dict({"n_points": 512}).anti_alias == 0
    with pytest.raises(ValueError, match="anti_alias"):
        FeatureSettings.from_dict({"anti_alias": 2})
