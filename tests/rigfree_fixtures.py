"""Shared pieces of the rig-free tests: a short four-wheel drive with every kind of
load transfer, on a world with a low sample rate (fast to simulate)."""

from __future__ import annotations

import functools

import numpy as np

#: A world whose sensors sample at 5.1 kHz (a 205/55R16 at 221 kPa).
WORLD_SEED = 32


def test_profile(rate: float = 100.0, v0: float = 20.0):
    """Cruise, brake, cruise, accelerate, a left and a right corner (13.5 s)."""
    from smarttire.simulate.vehicle import DriveProfile

    parts = [(2.0, 0.0, 0.0), (2.0, -3.0, 0.0), (1.5, 0.0, 0.0), (2.0, 2.0, 0.0),
             (3.0, 0.0, 4.0), (3.0, 0.0, -4.0)]
    ax, ay = [], []
    for duration, a_x, a_y in parts:
        n = int(duration * rate)
        ax.append(np.full(n, a_x))
        ay.append(a_y * np.sin(np.pi * np.arange(n) / n))
    ax_, ay_ = np.concatenate(ax), np.concatenate(ay)
    t = np.arange(ax_.size) / rate
    speed = v0 + np.concatenate([[0.0], np.cumsum(ax_[:-1]) / rate])
    return DriveProfile(t, speed, np.gradient(speed, t), ay_)


def drive(seed: int = 1, vehicle=None, start: float = 0.0, **kwargs):
    """The four recordings of :func:`test_profile` on world :data:`WORLD_SEED`."""
    from smarttire.simulate.vehicle import Vehicle, simulate_vehicle
    from smarttire.simulate.world import draw_world

    profile = test_profile()
    return simulate_vehicle(draw_world(WORLD_SEED), vehicle or Vehicle(),
                            float(profile.time[-1]), seed=seed, profile=profile, start=start,
                            **kwargs)


@functools.cache
def default_drive():
    """:func:`drive` with its defaults, made once per test session (do not change it)."""
    return drive()


@functools.cache
def rig_models(wheels=("FL", "FR", "RL", "RR")):
    """Each wheel's model, calibrated on its tyre's quick rig campaign with its own unit."""
    from smarttire.pipeline import calibrate
    from smarttire.simulate.campaign import campaign_design
    from smarttire.simulate.conditions import simulate_condition
    from smarttire.simulate.vehicle import WHEELS, wheel_sensor
    from smarttire.simulate.world import draw_world

    world = draw_world(WORLD_SEED)
    design = campaign_design("quick", world.seeds["campaign"])
    out = {}
    for wheel in wheels:
        sensor = wheel_sensor(world, wheel)
        recs = [simulate_condition(
            row["load"], row["pressure"], row["tread_depth"], row["slip_angle"], row["speed"],
            int(row["n_revolutions"]), sample_rate=world.sample_rate, tire=world.tire,
            sensor=sensor, seed=int(row["seed"]) + WHEELS.index(wheel),
            temperature=world.rig.temperature) for row in design.to_dict("records")]
        out[wheel] = calibrate(recs, methods="deflection_rls,contact_length_rls,lateral_mlr")
    return out
