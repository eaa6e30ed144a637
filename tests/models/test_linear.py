"""Multiple linear regression: recovers known coefficients; JSON; bad input."""

import numpy as np
import pytest
import statsmodels.api as sm
from hypothesis import given, settings
from hypothesis import strategies as st

from smarttire.errors import MissingInputError, ModelFileError
from smarttire.models import LinearModel


@given(
    b0=st.floats(-5, 5),
    b1=st.floats(-1e3, 1e3),
    b2=st.floats(-50, 50),
)
@settings(max_examples=30, deadline=None)
def test_recovers_the_coefficients(b0, b1, b2):
    rng = np.random.default_rng(0)
    table = {"lateral_deflection": 1e-3 * rng.standard_normal(50),
             "lateral_slope": 1e-2 * rng.standard_normal(50)}
    table["slip_angle"] = b0 + b1 * table["lateral_deflection"] + b2 * table["lateral_slope"]
    model = LinearModel("slip_angle", ["lateral_deflection", "lateral_slope"]).fit(table)
    assert model.intercept_ == pytest.approx(b0, abs=1e-9)
    assert model.coef_["lateral_deflection"] == pytest.approx(b1, abs=1e-6)
    assert model.coef_["lateral_slope"] == pytest.approx(b2, abs=1e-7)


def test_product_terms_and_statsmodels_agree():
    rng = np.random.default_rng(1)
    t = {"a": rng.normal(size=80), "b": rng.normal(size=80)}
    t["y"] = 1 + 2 * t["a"] + 0.5 * t["a"] * t["b"] + 0.1 * rng.normal(size=80)
    model = LinearModel("y", ["a", "b", "a*b"]).fit(t)
    x = np.column_stack([np.ones(80), t["a"], t["b"], t["a"] * t["b"]])
    ols = sm.OLS(t["y"], x).fit()
    assert np.allclose(model.predict(t), ols.fittedvalues)


def test_missing_regressor_names_it():
    model = LinearModel("y", ["a", "b"])
    with pytest.raises(MissingInputError, match="'b'"):
        model.fit({"a": np.ones(5), "y": np.ones(5)})


def test_json_round_trip_and_validation():
    t = {"a": np.arange(10.0), "y": 3 * np.arange(10.0)}
    model = LinearModel("y", ["a"]).fit(t)
    again = LinearModel.from_dict(model.to_dict())
    assert np.allclose(again.predict(t), model.predict(t))
    bad = model.to_dict()
    del bad["coefficients"]["a"]
    with pytest.raises(ModelFileError):
        LinearModel.from_dict(bad)
