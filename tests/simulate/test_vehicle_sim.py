"""The four-wheel vehicle: its loads add up to its weight, and `smarttire vehicle`
recovers its mass from four rig-calibrated wheels."""

from __future__ import annotations

import math

import numpy as np
import pytest

from smarttire.constants import G
from smarttire.simulate.vehicle import (
    CAN_CHANNELS,
    WHEELS,
    Vehicle,
    drive_profile,
    total_load,
    wheel_loads,
)
from tests.rigfree_fixtures import default_drive, rig_models


@pytest.fixture(scope="module")
def recordings():
    return default_drive()


def test_statics_hold_the_weight_whatever_the_accelerations():
    v = Vehicle(mass=1800.0, cg_to_front=1.3, cg_height=0.6, cg_lateral=0.01)
    ax, ay = np.array([0.0, -4.0, 2.0, 0.0, -3.0]), np.array([0.0, 0.0, 0.0, 5.0, -4.0])
    loads = wheel_loads(v, ax, ay)
    assert np.allclose(sum(loads.values()), v.mass * G, rtol=1e-12)
    rear = loads["RL"] + loads["RR"]
    # ΔF_rear = m·ax·h/L; the lateral transfer m·ay·h/t, split by the roll stiffness
    assert rear[1] - rear[0] == pytest.approx(v.mass * -4.0 * 0.6 / v.wheelbase)
    right_front = loads["FR"][3] - loads["FR"][0]
    assert right_front == pytest.approx(v.roll_split_front * v.mass * 5.0 * 0.6 / v.track)
    with pytest.raises(ValueError):
        Vehicle(cg_to_front=3.0)


def test_the_four_loads_sum_to_the_weight_at_standstill_and_cruising(recordings):
    v = Vehicle()
    static = total_load(recordings)
    assert np.allclose(static, v.mass * G, rtol=1e-9)  # quasi-static, whatever the motion
    rec = recordings["FL"]
    ax, ay = rec["vehicle_acc_longitudinal"], rec["vehicle_acc_lateral"]
    cruise = (np.abs(ax) < 0.2) & (np.abs(ay) < 0.2) & (rec["time"] < 2.0)
    assert cruise.sum() > 1000
    dynamic = total_load(recordings, "load_dynamic")[cruise] / (v.mass * G) - 1.0
    roughness = 0.0
    from smarttire.simulate.world import draw_world
    from tests.rigfree_fixtures import WORLD_SEED

    roughness = draw_world(WORLD_SEED).road.roughness
    # four independent roads: the sum's relative rms is about half one wheel's
    assert float(np.std(dynamic)) < roughness
    assert abs(float(np.mean(dynamic))) < roughness
    standstill = wheel_loads(v, 0.0, 0.0)
    assert float(sum(standstill.values())) == pytest.approx(v.mass * G, rel=1e-12)


def test_recordings_carry_labels_and_bus_channels(recordings):
    for wheel in WHEELS:
        rec = recordings[wheel]
        for name in ("load", "load_dynamic", *CAN_CHANNELS):
            assert name in rec.channels
        assert rec.metadata["wheel"] == wheel
    fl, rl = recordings["FL"], recordings["RL"]
    braking = (fl["vehicle_acc_longitudinal"] < -2.5)
    assert np.mean(fl["load"][braking]) > np.mean(fl["load"][fl["time"] < 1.5])
    assert np.mean(rl["load"][braking]) < np.mean(rl["load"][rl["time"] < 1.5])
    left_turn = fl["vehicle_acc_lateral"] > 3.0
    assert np.mean(fl["slip_angle"][left_turn]) > 0.5


def test_random_profiles_stay_in_their_speed_band():
    p = drive_profile(120.0, np.random.default_rng(3))
    assert p.speed.min() > 6.0 and p.speed.max() < 33.0
    assert p.ax.min() < -1.0 and p.ax.max() > 0.5 and np.abs(p.ay).max() > 1.0


def test_smarttire_vehicle_recovers_the_mass_from_rig_calibrated_wheels(recordings, tmp_path):
    import json

    from click.testing import CliRunner

    from smarttire.cli import main
    from smarttire.io.tables import write_table
    from smarttire.pipeline import estimate

    models = rig_models()
    args = []
    for wheel in WHEELS:
        path = tmp_path / f"{wheel}.csv"
        write_table(estimate(recordings[wheel], models[wheel]).table, path)
        args += [f"--{wheel.lower()}", str(path)]
    v = Vehicle()
    result = CliRunner().invoke(main, ["vehicle", *args, "--wheelbase", str(v.wheelbase),
                                       "--track", str(v.track), "--json"])
    assert result.exit_code == 0, result.output
    est = json.loads(result.output)
    # vehicle.py's σ is the scatter's only; the load models' cross-validated bias
    # (independent per wheel: the sum's relative bias is half of one's) is added
    bias = float(np.mean([m.tracking.load_bias for m in models.values()])) / 2.0
    sigma = math.hypot(est["mass_std"], bias * v.mass)
    assert abs(est["mass"] - v.mass) < 3.0 * sigma, (est, sigma)
    assert abs(est["h_cg"] - v.cg_height) < 3.0 * est["h_cg_std"] + 0.1
