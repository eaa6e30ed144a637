"""A campaign that cannot identify a term fits without it and says so."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from smarttire.models.load import (
    DeflectionLoadModel,
    n_levels,
    unidentified_terms,
)

TRUE = {"p00": 1e-3, "p10": 4e-6, "p01": -2e-5, "p11": -4e-9, "p02": 3e-8}


def deflection(L, P):
    return (TRUE["p00"] + TRUE["p10"] * L + TRUE["p01"] * P + TRUE["p11"] * L * P
            + TRUE["p02"] * P**2)


def test_levels_are_counted_within_a_tolerance():
    assert n_levels(np.array([220.0, 220.2, 219.9, np.nan]), 0.5) == 1
    assert n_levels(np.array([200.0, 220.0, 200.1]), 0.5) == 2
    assert n_levels(np.array([np.nan]), 0.5) == 0


@settings(max_examples=30, deadline=None)
@given(st.floats(150.0, 300.0))
def test_one_pressure_fits_load_alone_and_says_so(pressure):
    L = np.tile([3600.0, 5000.0, 6700.0], 4)
    P = np.full(L.size, pressure)
    y = deflection(L, P)
    m = DeflectionLoadModel().fit(L, P, y)
    assert {t: m.coef_[t] for t in ("p01", "p11", "p02")} == {"p01": 0.0, "p11": 0.0,
                                                              "p02": 0.0}
    # at the campaign's pressure the fit is exact: the slope there is p10 + p11·P
    assert m.coef_["p10"] == pytest.approx(TRUE["p10"] + TRUE["p11"] * pressure, rel=1e-6)
    np.testing.assert_allclose(m.invert(y, P), L, rtol=1e-7)
    notes = m.notes()
    assert len(notes) == 1 and "p01, p11, p02 not fitted" in notes[0]
    assert f"{pressure:.4g} kPa" in notes[0]
    back = DeflectionLoadModel.from_dict(m.to_dict())
    assert back.notes() == notes


def test_two_pressures_leave_out_the_square_only():
    L = np.tile([3600.0, 5000.0, 6700.0], 4)
    P = np.repeat([200.0, 240.0], 6)
    y = deflection(L, P)
    m = DeflectionLoadModel().fit(L, P, y)
    assert m.coef_["p02"] == 0.0 and list(m.unidentified_) == ["p02"]
    # the same as least squares on the identifiable columns (numpy, raw units)
    X = np.column_stack([np.ones_like(L), L, P, L * P])
    p00, p10, p01, p11 = np.linalg.lstsq(X, y, rcond=None)[0]
    got = [m.coef_[t] for t in ("p00", "p10", "p01", "p11")]
    np.testing.assert_allclose(got, [p00, p10, p01, p11], rtol=1e-6)


def test_three_pressures_identify_everything():
    L = np.tile([3600.0, 5000.0, 6700.0], 3)
    P = np.repeat([200.0, 220.0, 240.0], 3)
    m = DeflectionLoadModel().fit(L, P, deflection(L, P))
    assert m.unidentified_ == {} and m.notes() == []
    for term, value in TRUE.items():
        assert m.coef_[term] == pytest.approx(value, rel=1e-5, abs=1e-12)


def test_one_load_is_refused():
    L = np.full(9, 5000.0)
    P = np.repeat([200.0, 220.0, 240.0], 3)
    with pytest.raises(ValueError, match="one load"):
        DeflectionLoadModel().fit(L, P, deflection(L, P))
    assert "p10" in unidentified_terms(L, P)


def test_calibrate_on_one_drive_says_which_terms_it_left_out(tmp_path):
    from smarttire.cli import main
    from smarttire.io import write
    from smarttire.simulate import simulate_drive

    drive = tmp_path / "drive.parquet"
    write(simulate_drive("load-steps", seed=8, duration=5.0), drive)
    res = CliRunner().invoke(main, ["calibrate", str(drive), "-o", str(tmp_path / "m.json")])
    assert res.exit_code == 0, res.output
    assert "note: method deflection_rls: deflection: p01, p11, p02 not fitted (one pressure" \
        in res.output
