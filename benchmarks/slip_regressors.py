"""Does the slip angle regression gain from more regressors? (issue 4)

Run: ``.venv/bin/python benchmarks/slip_regressors.py``

Fits the multiple linear regression of the slip angle on the campaign's
revolutions with the paper's two features (peak lateral deflection, initial
slope; Singh & Taheri section 4.2) and with more (the load, the speed, the
load × deflection interaction; the load on the drives is the estimated one,
not the label), then prints each variant's RMS slip angle error on held-out
slip-sweep, cornering and mixed drives, with the campaign's sensor part and
with other parts.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from smarttire.models import LinearModel
from smarttire.pipeline import _clean, calibrate, campaign_features, estimate
from smarttire.simulate import SensorParameters, simulate_drive, write_campaign

VARIANTS = {
    "paper: deflection + slope": ["lateral_deflection", "lateral_slope"],
    "+ load": ["lateral_deflection", "lateral_slope", "load"],
    "+ load, load x deflection": ["lateral_deflection", "lateral_slope", "load",
                                  "lateral_deflection*load"],
    "+ speed": ["lateral_deflection", "lateral_slope", "speed"],
    "slope only": ["lateral_slope"],
    "deflection only": ["lateral_deflection"],
}


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        write_campaign(Path(tmp), seed=0)
        model = calibrate([Path(tmp)])
        table = campaign_features([Path(tmp)]).table
    rows = _clean(table, ["slip_angle", "lateral_deflection", "lateral_slope", "load", "speed"])
    fits = {name: LinearModel("slip_angle", terms).fit(rows) for name, terms in VARIANTS.items()}
    drives = []
    for scenario in ("slip-sweep", "cornering", "mixed"):
        for seed in (100, 101):
            for sensor in (SensorParameters(), SensorParameters(unit_seed=None)):
                result = estimate(simulate_drive(scenario, seed=seed, sensor=sensor), model)
                feats = result.features
                inputs = {c: feats[c].to_numpy() for c in feats.columns}
                inputs["load"] = result.table["load"].to_numpy()  # estimated, not the label
                drives.append((inputs, feats["slip_angle"].to_numpy()))
    print(f"{'regressors':<28} {'campaign RMSE':>14} {'drives RMS':>11} {'worst drive':>12}  [deg]")
    for name, fit in fits.items():
        rms = [np.sqrt(np.nanmean((fit.predict(x) - y) ** 2)) for x, y in drives]
        print(f"{name:<28} {fit.stats_['rmse']:14.4f} {np.mean(rms):11.4f} {np.max(rms):12.4f}")


if __name__ == "__main__":
    main()
