"""Segmentation into revolutions and contact edges, on a closed-form toy signal."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from smarttire.constants import G
from smarttire.revolutions import (
    contiguous_segments,
    find_patch_centres,
    lowest_level,
    parabolic_peak,
    segment_revolutions,
)
from tests.toy_signal import PATCH, toy_recording


def _segment(rec):
    return segment_revolutions(rec.time, rec.acc_radial, rec.acc_tangential, rec.sample_rate)


def test_constant_speed_finds_every_inner_patch():
    rec, centres = toy_recording(duration=2.0, speed=16.0)
    revs = _segment(rec)
    assert revs.n_revolutions == centres.size - 2
    assert np.allclose(revs.centre, centres[1:-1], atol=1e-5)
    assert np.allclose(revs.period, 2 * np.pi * 0.31 / 16.0, rtol=1e-3)


def test_speed_ramp_finds_every_revolution():
    rec, centres = toy_recording(duration=3.0, speed=(6.0, 35.0), noise=3.0, offset=20.0)
    revs = _segment(rec)
    assert revs.n_revolutions == centres.size - 2
    assert np.allclose(revs.centre, centres[1:-1], atol=5e-5)
    # Periods shrink as the speed grows.
    assert np.all(np.diff(revs.period) < 0)


@given(speed=st.floats(8.0, 40.0), seed=st.integers(0, 1000))
@settings(max_examples=15, deadline=None)
def test_noise_and_offset_do_not_miss_or_invent_patches(speed, seed):
    rec, centres = toy_recording(duration=1.5, speed=speed, noise=0.4 * 9.81 * 3,
                                 offset=3 * 9.81, seed=seed)
    revs = _segment(rec)
    # None missed (a patch at either end may or may not be complete) ...
    assert revs.n_revolutions >= centres.size - 2
    # ... and none invented: each found centre is a true one, or a patch at
    # one of the recording's ends, which the toy leaves out.
    nearest = np.abs(revs.centre[:, None] - centres[None, :]).min(axis=1)
    at_end = (revs.centre < centres[0]) | (revs.centre > centres[-1])
    assert np.all((nearest < 1e-3) | at_end)
    assert at_end.sum() <= 2
    assert np.all(np.diff(revs.centre) > 0.8 * np.median(revs.period))


def test_gravity_alone_makes_no_patch_at_a_crawl():
    # Below 2 g / (1 - threshold) = 4 g a block's level taken near level + g
    # sees gravity alone take the reading 2 g under it: the patches found there
    # would be gravity's. No patch at all is better than invented ones.
    assert lowest_level(0.5) == 4 * G
    for speed in (1.0, 1.5, 2.0, 3.0):  # level 0.3-3 g on the toy's 0.31 m
        assert speed**2 / 0.31 < lowest_level()
        rec, _ = toy_recording(duration=8.0, speed=speed)
        centres, _ = find_patch_centres(rec.time, rec.acc_radial, rec.sample_rate)
        assert centres.size == 0
        # even as a flat gravity signal with no patch in it
        flat = speed**2 / 0.31 + G * np.cos(rec.time * speed / 0.31)
        assert find_patch_centres(rec.time, flat, rec.sample_rate)[0].size == 0


def test_patches_are_found_just_above_the_lowest_level():
    speed = 1.3 * np.sqrt(lowest_level() * 0.31)  # level 1.7 × the lowest
    rec, centres = toy_recording(duration=6.0, speed=speed)
    revs = _segment(rec)
    assert revs.n_revolutions == centres.size - 2
    # gravity, a sixth of the level here, tilts the dip: its crossings, and so
    # the centre, move by up to a few percent of the 27 ms patch
    assert np.allclose(revs.centre, centres[1:-1], atol=1e-3)


def test_contact_duration_is_patch_length_over_speed():
    rec, _ = toy_recording(duration=1.0, speed=20.0)
    revs = _segment(rec)
    assert np.allclose(revs.contact_duration, PATCH / 20.0, rtol=1e-2)
    assert np.all(revs.leading < revs.centre) and np.all(revs.trailing > revs.centre)


def test_a_gap_is_never_integrated_across():
    rec, _ = toy_recording(duration=2.0, speed=16.0)
    keep = (rec.time < 0.9) | (rec.time > 1.05)
    gapped = rec.take(np.flatnonzero(keep))
    revs = _segment(gapped)
    assert revs.spans_gap.any()
    gap_rev = revs.spans_gap
    # Every revolution marked as spanning the gap has a neighbour patch across it.
    assert np.all((revs.start[gap_rev] < 1.05 + 0.2) & (revs.stop[gap_rev] > 0.9 - 0.2))
    assert not revs.spans_gap[:2].any() and not revs.spans_gap[-2:].any()


def test_contiguous_segments_split_at_gaps():
    t = np.r_[np.arange(10), np.arange(20, 25)] / 10.0
    assert contiguous_segments(t, 10.0) == [(0, 10), (10, 15)]


@given(true=st.floats(-0.49, 0.49))
def test_parabolic_peak_is_exact_for_a_parabola(true):
    x = np.arange(7.0)
    y = 3.0 - 2.0 * (x - 3.0 - true) ** 2
    assert np.isclose(parabolic_peak(y, np.array([3]))[0], true, atol=1e-9)


def test_too_short_a_recording_has_no_revolution():
    rec, _ = toy_recording(duration=0.2, speed=16.0)
    assert _segment(rec).n_revolutions == 0
