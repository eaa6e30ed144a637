"""Closed-form tests of the signal functions."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from smarttire.signal import (
    double_integrate_highpass,
    double_integrate_periodic,
    highpass,
    highpass_periodic,
    resample_uniform,
)


def _periodic_shape(n: int, period: float, amplitudes: list[float]):
    """A displacement of harmonics 2.. and its exact second derivative."""
    t = period * np.arange(n) / n
    d = np.zeros(n)
    a = np.zeros(n)
    for k, amp in enumerate(amplitudes, start=2):
        w = 2 * np.pi * k / period
        d += amp * np.cos(w * t + 0.3 * k)
        a += -amp * w**2 * np.cos(w * t + 0.3 * k)
    return t, d, a


@given(
    amplitudes=st.lists(st.floats(-0.01, 0.01), min_size=1, max_size=20),
    period=st.floats(0.02, 1.0),
)
@settings(max_examples=50, deadline=None)
def test_double_integration_recovers_a_periodic_displacement(amplitudes, period):
    _, d, a = _periodic_shape(256, period, amplitudes)
    assert np.allclose(double_integrate_periodic(a, period), d, atol=1e-12)


def test_double_integration_of_a_contact_patch_shape():
    """A smooth flat-bottomed dip (a patch) differentiated twice integrates back."""
    n, period = 1024, 0.12
    phi = 2 * np.pi * np.arange(n) / n - np.pi
    d = 0.015 * np.exp(-((phi / 0.25) ** 8))  # flat top, sharp edges
    spectrum = np.fft.rfft(d)
    k = np.arange(spectrum.size)
    a = np.fft.irfft(spectrum * -((2 * np.pi * k / period) ** 2), n)
    expected = highpass_periodic(d, 1)
    assert np.allclose(double_integrate_periodic(a, period), expected, atol=1e-12)
    assert np.isclose(double_integrate_periodic(a, period).max(), expected.max())


def test_bias_and_first_harmonic_do_not_reach_the_displacement():
    _, d, a = _periodic_shape(128, 0.1, [0.002, -0.001])
    phi = 2 * np.pi * np.arange(128) / 128
    polluted = a + 50.0 + 9.81 * np.cos(phi + 0.4)  # offset and gravity
    assert np.allclose(double_integrate_periodic(polluted, 0.1), d, atol=1e-12)


def test_rows_are_revolutions_with_their_own_period():
    _, d1, a1 = _periodic_shape(64, 0.1, [0.001])
    _, d2, a2 = _periodic_shape(64, 0.2, [0.003, 0.001])
    out = double_integrate_periodic(np.vstack([a1, a2]), np.array([0.1, 0.2]))
    assert np.allclose(out, np.vstack([d1, d2]), atol=1e-12)


def test_time_domain_integration_without_filter_drifts_quadratically():
    """Figure 8a: an unfiltered bias b integrates to b t²/2."""
    fs, b = 1000.0, 2.0
    t = np.arange(2000) / fs
    out = double_integrate_highpass(np.full(t.size, b), fs, cutoff=None)
    assert np.allclose(out, 0.5 * b * t**2, rtol=1e-3, atol=1e-9)


def test_time_domain_integration_with_filter_stays_bounded():
    """Figure 8b: with the high-pass, a bias does not run away."""
    fs = 1000.0
    t = np.arange(5000) / fs
    acc = 3.0 + -((2 * np.pi * 8) ** 2) * 0.01 * np.sin(2 * np.pi * 8 * t)
    out = double_integrate_highpass(acc, fs, cutoff=1.0)
    core = slice(1500, 3500)  # away from the filters' edge transients
    assert np.max(np.abs(out[core])) < 0.02
    assert np.allclose(out[core], 0.01 * np.sin(2 * np.pi * 8 * t[core]), atol=2.5e-3)


def test_highpass_removes_a_constant():
    x = np.full(4000, 7.0) + np.sin(2 * np.pi * 50 * np.arange(4000) / 1000.0)
    y = highpass(x, 1000.0, 5.0)
    assert abs(np.mean(y[500:-500])) < 1e-2


def test_cutoff_beyond_nyquist_is_an_error():
    with pytest.raises(ValueError, match="Nyquist"):
        highpass(np.zeros(100), 100.0, 60.0)


def test_resample_uniform_is_linear_interpolation():
    t = np.linspace(0, 1, 11)
    out = resample_uniform(t, 2 * t, 0.0, 1.0, 4)
    assert np.allclose(out, [0.0, 0.5, 1.0, 1.5])


@pytest.mark.parametrize("name", ["highpass"])
def test_time_domain_filters_are_scipys_butterworth_forward_and_back(name):
    """scipy.signal is imported lazily; the result is still its sosfiltfilt."""
    import scipy.signal

    import smarttire.signal

    fs, cutoff, order = 1000.0, 20.0, 4
    x = np.random.default_rng(0).normal(size=3000)
    sos = scipy.signal.butter(order, cutoff, btype=name, fs=fs, output="sos")
    expected = scipy.signal.sosfiltfilt(sos, x)
    out = getattr(smarttire.signal, name)(x, fs, cutoff, order)
    assert np.array_equal(out, expected)
    # The design is kept: a second call gives the same, bit for bit.
    assert np.array_equal(getattr(smarttire.signal, name)(x, fs, cutoff, order), expected)
