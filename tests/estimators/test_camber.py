"""Camber's share of the slip angle: measured on a rig campaign that tilts the wheel,
taken out where a drive gives its camber, and said when it cannot be."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from smarttire.errors import ModelFileError
from smarttire.estimators.model import CalibratedModel
from smarttire.pipeline import calibrate, estimate
from smarttire.recording import Recording
from smarttire.simulate import TireParameters, campaign_design, simulate_condition, simulate_drive

#: The tyre's camber-to-slip coupling in the simulator [deg of slip per deg of camber].
COUPLING = 0.04
RATE = 5000.0
TIRE = TireParameters(camber_slip=COUPLING)


def _campaign(cambers: tuple[float, ...]) -> list[Recording]:
    design = campaign_design("small", cambers=cambers)
    recs = []
    for row in design.to_dict("records"):
        rec = simulate_condition(
            row["load"], row["pressure"], row["tread_depth"], row["slip_angle"], row["speed"],
            int(row["n_revolutions"]), sample_rate=RATE, tire=TIRE, seed=int(row["seed"]),
            camber=float(row.get("camber", 0.0)))
        if "camber" in row:
            rec.metadata["camber"] = float(row["camber"])
        recs.append(rec)
    return recs


@pytest.fixture(scope="module")
def tilted_model() -> CalibratedModel:
    return calibrate(_campaign((-2.0, 2.0)))


@pytest.fixture(scope="module")
def flat_model() -> CalibratedModel:
    return calibrate(_campaign(()))


@pytest.fixture(scope="module")
def cambered_drive() -> Recording:
    return simulate_drive("straight", seed=3, duration=4.0, sample_rate=RATE, tire=TIRE,
                          camber=1.5)


def _bias(model: CalibratedModel, rec: Recording) -> float:
    table = estimate(rec, model).table
    return float(np.nanmean(table["slip_angle"].to_numpy()) - np.mean(rec["slip_angle"]))


def test_the_design_adds_camber_conditions_without_changing_the_others() -> None:
    plain = campaign_design("small", seed=4)
    tilted = campaign_design("small", seed=4, cambers=(-2.0, 2.0))
    assert len(tilted) == len(plain) + 2
    assert "camber" not in plain
    shared = [c for c in plain.columns]
    assert tilted[shared].iloc[: len(plain)].equals(plain)
    assert tilted["camber"].tolist()[-2:] == [-2.0, 2.0]
    assert (tilted["camber"].iloc[: len(plain)] == 0.0).all()


def test_the_coupling_the_campaign_was_simulated_with_is_recovered(tilted_model) -> None:
    term = tilted_model.camber[tilted_model.chosen["slip_angle"]]
    assert term["range"] == [-2.0, 2.0]
    assert abs(term["per_degree"] - COUPLING) < max(3 * term["std"], 0.1 * COUPLING)


def test_a_campaign_at_zero_camber_measures_no_term(flat_model) -> None:
    assert flat_model.camber == {}


def test_a_given_camber_takes_the_bias_out(tilted_model, flat_model, cambered_drive) -> None:
    # Without the term the slip angle reads the camber's share, 0.04 x 1.5 = 0.06 deg.
    assert _bias(flat_model, cambered_drive) == pytest.approx(COUPLING * 1.5, abs=0.02)
    assert abs(_bias(tilted_model, cambered_drive)) < 0.02


def test_the_correction_widens_the_slip_std(tilted_model, cambered_drive) -> None:
    meta = {k: v for k, v in cambered_drive.metadata.items() if k != "camber"}
    bare = Recording({n: cambered_drive[n] for n in cambered_drive.channel_names},
                     cambered_drive.sample_rate, meta)
    with_camber = estimate(cambered_drive, tilted_model).table["slip_angle_std"]
    without = estimate(bare, tilted_model).table["slip_angle_std"]
    assert (with_camber.to_numpy() >= without.to_numpy()).all()
    assert (with_camber.to_numpy() > without.to_numpy()).any()


def test_what_cannot_be_corrected_is_said(tilted_model, flat_model, cambered_drive) -> None:
    lines = estimate(cambered_drive, flat_model).warnings
    assert any("camber is 1.5 deg and the campaign had none" in w for w in lines)
    meta = {k: v for k, v in cambered_drive.metadata.items() if k != "camber"}
    bare = Recording({n: cambered_drive[n] for n in cambered_drive.channel_names},
                     cambered_drive.sample_rate, meta)
    lines = estimate(bare, tilted_model).warnings
    assert any("this drive gives no camber" in w for w in lines)
    assert not any("camber" in w for w in estimate(cambered_drive, tilted_model).warnings)


def test_the_term_round_trips_and_is_validated(tilted_model, tmp_path: Path) -> None:
    path = tilted_model.save(tmp_path / "model.json")
    again = CalibratedModel.load(path)
    assert again.camber == tilted_model.camber
    data = json.loads(path.read_text())
    name = tilted_model.chosen["slip_angle"]
    bad = json.loads(json.dumps(data))
    bad["camber"][name]["per_degree"] = 1e6
    with pytest.raises(ModelFileError, match="per_degree"):
        CalibratedModel.from_dict(bad)
    bad = json.loads(json.dumps(data))
    bad["camber"][tilted_model.chosen["load"]] = bad["camber"][name]
    with pytest.raises(ModelFileError, match="not a fitted slip angle method"):
        CalibratedModel.from_dict(bad)
