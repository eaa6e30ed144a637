"""Equation (1) load models: the fit recovers its coefficients, inversion, JSON."""

import json

import numpy as np
import pytest
import statsmodels.api as sm
from hypothesis import given, settings
from hypothesis import strategies as st

from smarttire.errors import ModelFileError
from smarttire.models import ContactLengthLoadModel, DeflectionLoadModel, TreadDepthModel

LOADS = np.linspace(3600.0, 6700.0, 5)
PRESSURES = np.array([200.0, 220.0, 241.0])


def _grid():
    L, P = np.meshgrid(LOADS, PRESSURES)
    return L.ravel(), P.ravel()


def _eq1(c, L, P):
    return c["p00"] + c["p10"] * L + c["p01"] * P + c["p11"] * L * P + c["p02"] * P**2


coefficients = st.fixed_dictionaries(
    {
        "p00": st.floats(-0.02, 0.02),
        "p10": st.floats(1e-6, 5e-6),
        "p01": st.floats(-1e-4, 1e-4),
        "p11": st.floats(-1e-8, 1e-8),
        "p02": st.floats(-2e-7, 2e-7),
    }
)


@given(coef=coefficients)
@settings(max_examples=40, deadline=None)
def test_fit_recovers_the_coefficients_it_was_made_with(coef):
    L, P = _grid()
    model = DeflectionLoadModel().fit(L, P, _eq1(coef, L, P))
    y = _eq1(coef, L, P)
    assert np.allclose(model.predict(L, P), y, rtol=0, atol=1e-12 + 1e-9 * np.abs(y).max())
    for name, value in coef.items():
        assert model.coef_[name] == pytest.approx(value, rel=1e-6, abs=1e-12)


@given(coef=coefficients)
@settings(max_examples=40, deadline=None)
def test_inversion_gives_back_the_load(coef):
    L, P = _grid()
    model = DeflectionLoadModel().fit(L, P, _eq1(coef, L, P))
    assert np.allclose(model.invert(model.predict(L, P), P), L, rtol=1e-6)


def test_fit_agrees_with_statsmodels_ols_on_noisy_data():
    rng = np.random.default_rng(3)
    L, P = _grid()
    L, P = np.tile(L, 4), np.tile(P, 4)
    coef = {"p00": 0.003, "p10": 3e-6, "p01": -2e-5, "p11": -4e-9, "p02": 2e-8}
    y = _eq1(coef, L, P) + 1e-4 * rng.standard_normal(L.size)
    model = DeflectionLoadModel().fit(L, P, y)
    ols = sm.OLS(y, np.column_stack([np.ones_like(L), L, P, L * P, P**2])).fit()
    assert np.allclose(model.predict(L, P), ols.fittedvalues, atol=1e-10)
    assert model.stats_["r2"] == pytest.approx(ols.rsquared, rel=1e-9)
    assert model.stats_["n"] == L.size


def test_json_round_trip():
    L, P = _grid()
    model = ContactLengthLoadModel().fit(L, P, 0.02 + 2e-5 * L - 1e-4 * P)
    again = ContactLengthLoadModel.from_dict(json.loads(json.dumps(model.to_dict())))
    assert again.coef_ == model.coef_
    assert np.allclose(again.invert(0.1, 220.0), model.invert(0.1, 220.0))
    assert again.range_ == {"load": [3600.0, 6700.0], "pressure": [200.0, 241.0]}


def test_too_few_revolutions_is_an_error():
    with pytest.raises(ValueError, match="at least 7"):
        DeflectionLoadModel().fit([1.0, 2.0], [1.0, 2.0], [1.0, 2.0])


@pytest.mark.parametrize(
    "data, message",
    [
        ({}, "coefficients"),
        ({"coefficients": {"p00": 1.0}}, "p10"),
        ({"coefficients": {"p00": "x", "p10": 1, "p01": 1, "p11": 1, "p02": 1}}, "p00"),
    ],
)
def test_bad_model_dicts_say_what_is_wrong(data, message):
    with pytest.raises(ModelFileError, match=message):
        DeflectionLoadModel.from_dict(data)


def test_speed_and_tread_terms_are_recovered_and_inverted():
    rng = np.random.default_rng(0)
    L = rng.uniform(3600, 6700, 200)
    P = rng.uniform(200, 241, 200)
    V = rng.uniform(11, 28, 200)
    T = rng.uniform(2, 8, 200)
    coef = {"p00": 0.004, "p10": 3e-6, "p01": -2e-5, "p11": -4e-9, "p02": 2e-8}
    y = _eq1(coef, L, P) - 3e-7 * V**2 - 3e-5 * T
    model = DeflectionLoadModel(speed_term=True, tread_term=True).fit(L, P, y, V, T)
    assert model.coef_["pv2"] == pytest.approx(-3e-7, rel=1e-6)
    assert model.coef_["pt"] == pytest.approx(-3e-5, rel=1e-6)
    assert np.allclose(model.invert(y, P, V, T), L, rtol=1e-8)
    with pytest.raises(ValueError, match="speed"):
        model.invert(y, P)
    again = DeflectionLoadModel.from_dict(json.loads(json.dumps(model.to_dict())))
    assert np.allclose(again.invert(y, P, V, T), L, rtol=1e-8)


def test_tread_depth_model_inverts_for_the_tread_depth():
    rng = np.random.default_rng(1)
    L, P, T = rng.uniform(3600, 6700, 100), rng.uniform(200, 241, 100), rng.uniform(2, 8, 100)
    cl = 0.05 + 1.5e-5 * L - 1e-4 * P + 3e-3 * T
    model = TreadDepthModel().fit(L, P, cl, tread_depth=T)
    assert np.allclose(model.invert_tread(cl, L, P), T, atol=1e-9)


def test_an_old_model_file_without_the_optional_terms_still_loads():
    L, P = _grid()
    model = DeflectionLoadModel().fit(L, P, 0.002 + 3e-6 * L - 1e-5 * P)
    data = model.to_dict()
    del data["coefficients"]["pv2"], data["coefficients"]["pt"], data["speed_term"]
    again = DeflectionLoadModel.from_dict(data)
    assert np.allclose(again.invert(model.predict(L, P), P), L)
