"""The size prior: a model from a tyre's designation and pressure, without a campaign."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from smarttire.errors import DataError
from smarttire.prior import (
    FEATURES,
    TERMS,
    fit_prior,
    load_prior,
    parse_designation,
    parse_pressure,
    prior_model,
)


def test_designations_parse_and_nonsense_is_refused():
    d = parse_designation("P225/60 R16 98V")
    assert (d.width, d.aspect, d.rim, d.load_index, d.speed_symbol) == (225, 60, 16, 98, "V")
    assert parse_designation("255/40ZR19").size == "255/40R19"
    assert parse_designation("205/55R16").outer_radius == pytest.approx(0.2032 + 0.11275)
    for bad in ("22/60R16", "225-60R16", "225/60R", "", "225/60R16 98 V extra"):
        with pytest.raises(DataError, match="225/60R16"):
            parse_designation(bad)
    with pytest.raises(DataError, match="passenger"):
        parse_designation("999/60R16")


def test_pressures_in_bar_psi_and_kpa():
    assert parse_pressure("2.4") == 240.0
    assert parse_pressure("35psi") == pytest.approx(241.3)
    assert parse_pressure("230 kPa") == 230.0
    for bad, why in (("25", "unit"), ("x", "number"), ("9bar", "plausible")):
        with pytest.raises(DataError, match=why):
            parse_pressure(bad)


def test_the_fitter_finds_a_known_surface():
    rng = np.random.default_rng(0)
    sizes = ["205/55R16", "225/60R16", "255/40R19", "185/65R15"]
    n = 400
    rows = pd.DataFrame({
        "size": rng.choice(sizes, n), "load": rng.uniform(3000, 7000, n),
        "pressure": rng.uniform(190, 250, n), "speed": rng.uniform(10, 28, n),
        "tread_depth": rng.uniform(2, 8, n),
        "slip_angle": np.where(np.arange(n) % 2 == 0, 0.0, rng.choice([-4, -2, 2, 4], n)),
    })
    truth = {f: rng.normal(0, 0.1, len(TERMS)) for f in FEATURES}
    from smarttire.prior import SizePrior

    known = SizePrior({f: list(c) for f, c in truth.items()})
    for feature in FEATURES:
        values = np.array([known.predict(feature, parse_designation(r.size), r.load, r.pressure,
                                         r.speed, r.tread_depth, r.slip_angle)[0]
                           for r in rows.itertuples()])
        rows[feature] = values
    fitted = fit_prior(rows, ridge=0.0)
    for feature in FEATURES:
        assert np.allclose(fitted.coefficients[feature], truth[feature], atol=1e-6)
        assert fitted.residual_std[feature] < 1e-9


def test_the_shipped_prior_was_fitted_and_measured_on_different_worlds():
    prior = load_prior()
    assert len(prior.fit_seeds) >= 40 and len(prior.held_out_seeds) >= 20
    assert not set(prior.fit_seeds) & set(prior.held_out_seeds)
    held = prior.held_out
    assert 0 < held["load_error_mean"] <= held["load_error_p95"]
    assert held["n_worlds"] == len(prior.held_out_seeds)


def test_the_prior_recovers_a_fitted_worlds_coefficients_within_its_sigma():
    """World 3 is one the prior was fitted on: its rig fit against the prior's."""
    from smarttire.estimators.selection import fit_methods
    from smarttire.features import RevolutionData, front_end
    from smarttire.simulate.campaign import campaign_design
    from smarttire.simulate.conditions import simulate_condition
    from smarttire.simulate.world import draw_world

    prior = load_prior()
    seed = 3
    assert seed in prior.fit_seeds
    world = draw_world(seed)
    parts = []
    for k, row in enumerate(campaign_design("quick", world.seeds["campaign"]).to_dict(
            "records")):
        if row["slip_angle"] != 0.0:
            continue
        rec = simulate_condition(row["load"], row["pressure"], row["tread_depth"], 0.0,
                                 row["speed"], int(row["n_revolutions"]),
                                 sample_rate=world.sample_rate, tire=world.tire,
                                 sensor=world.sensor, seed=int(row["seed"]),
                                 temperature=world.rig.temperature)
        data = front_end(rec, window_channels=())
        parts.append(data.with_columns(recording=np.full(len(data), k)))
    names = ("deflection_rls", "contact_length_rls")
    rig, _ = fit_methods(RevolutionData.concat(parts), names,
                         {n: {"speed_term": True} for n in names})
    model = prior_model(world.tire.size, 220.0)
    checked = 0
    for name in names:
        ours, theirs = model.methods[name].model_, rig[name].model_
        sigma = prior.coefficient_std[name]
        values = {t: (ours.coef_[t], theirs.coef_[t]) for t in ("p00", "p10", "p01", "p11",
                                                                 "p02", "pv2")}
        values["at_nominal"] = (float(ours.predict(5150.0, 220.0, 60 / 3.6)),
                                float(theirs.predict(5150.0, 220.0, 60 / 3.6)))
        values["slope_at_nominal"] = (float(ours.sensitivity(220.0)),
                                      float(theirs.sensitivity(220.0)))
        for term, (a, b) in values.items():
            assert abs(a - b) <= 3.0 * sigma[term], (name, term, a, b, sigma[term])
            checked += 1
    assert checked == 16
    # and a world it was not fitted on is not the same tyre: the prior is a prior
    assert model.tracking.load_bias == pytest.approx(prior.held_out["load_bias"])


def test_calibrate_prior_writes_a_model_estimate_reads(tmp_path):
    from click.testing import CliRunner

    from smarttire.cli import main
    from smarttire.estimators.model import CalibratedModel
    from smarttire.io import write
    from smarttire.simulate import simulate_drive

    out = tmp_path / "model.json"
    runner = CliRunner()
    result = runner.invoke(main, ["calibrate", "--prior", "225/60R16 98V", "--pressure", "2.2",
                                  "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert "expected load error" in result.output and "held-out worlds" in result.output
    model = CalibratedModel.load(out)
    assert model.chosen["load"] == "deflection_rls"
    assert model.campaign["prior"]["load_index"] == 98
    assert model.expected_error("load")["cv_error_p95"] > 0
    rec = tmp_path / "drive.parquet"
    write(simulate_drive("straight", duration=4.0, sample_rate=5000.0), rec)
    table = tmp_path / "table.csv"
    est = runner.invoke(main, ["estimate", str(rec), "-m", str(out), "-o", str(table)])
    assert est.exit_code == 0, est.output
    loads = pd.read_csv(table)["load"].to_numpy()
    assert np.isfinite(loads[-1]) and abs(loads[-1] / 5000.0 - 1) < 0.3


@pytest.mark.parametrize("args, exit_code, text", [
    (["--prior", "22/60R16", "--pressure", "2.4"], 1, "not a tyre designation"),
    (["--prior", "225/60R16", "--pressure", "25"], 2, "give the unit"),
    (["--prior", "225/60R16"], 2, "go together"),
    ([], 2, "Missing argument"),
])
def test_calibrate_prior_errors_are_one_line(tmp_path, args, exit_code, text):
    from click.testing import CliRunner

    from smarttire.cli import main

    result = CliRunner().invoke(main, ["calibrate", *args, "-o", str(tmp_path / "m.json")])
    assert result.exit_code == exit_code
    assert text in result.output and "Traceback" not in result.output
    assert not (tmp_path / "m.json").exists()
