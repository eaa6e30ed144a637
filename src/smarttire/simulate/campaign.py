"""Campaigns: a design of experiments written as a folder of recordings.

Like a rig campaign: each recording is one steady condition (load, pressure,
tread depth, slip angle, speed) of about 20 revolutions, written as
``OUTDIR/NNN_<condition>.<fmt>``, with ``OUTDIR/campaign.csv`` listing the
conditions and files.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from smarttire.constants import KMH
from smarttire.errors import DataError
from smarttire.simulate.conditions import simulate_condition
from smarttire.simulate.sensor import SensorParameters
from smarttire.simulate.shoulders import ShoulderSensors
from smarttire.simulate.tire import TireParameters

__all__ = ["DESIGNS", "SPEEDS", "campaign_design", "write_campaign"]

DESIGNS = ("default", "small", "quick")
#: Speeds a campaign's conditions are drawn from [km/h].
SPEEDS = np.arange(40.0, 101.0, 10.0)
FORMATS = ("parquet", "csv", "mf4", "tdms", "mat")


def campaign_design(design: str = "default", seed: int = 0,
                    cambers: Sequence[float] = ()) -> pd.DataFrame:
    """The conditions of a campaign.

    ``default``: full factorial load (5 levels, 3.6–6.7 kN, the paper's
    800–1500 lbf) × pressure (200, 220, 241 kPa, the paper's 29–35 psi) × tread
    depth (2, 5, 8 mm) at slip 0, plus slip angles −5…+5° in 1° steps at three
    loads, 220 kPa and 8 mm; 20 revolutions each. ``small``: 3 loads × 2
    pressures × 2 tread depths, plus slip −4, 0, +4° at the nominal load; 8
    revolutions each. ``quick``: 3 loads × the three pressures × 2 tread
    depths, plus slip −4…+4° in 2° steps at the middle load; 8 revolutions
    each (the smallest design with a middle load and a middle pressure, so
    the paper's Table 3 sensitivities can be read off it). Speeds (40–100
    km/h, :data:`SPEEDS`) are drawn per condition from the seed, so that a
    model fitted on the campaign sees speed vary.

    ``cambers`` adds one condition per camber [deg] at the middle load,
    220 kPa, 8 mm and zero slip, as a flat-track rig tilts the wheel, so that
    calibration can measure camber's share of the slip angle reading
    (:mod:`smarttire.estimators.camber`). Their speeds and seeds come from a
    stream of their own: the other conditions do not change.

    Parameters
    ----------
    design : {"default", "small", "quick"}
    seed : int
        Seeds the speeds and each condition's own seed.
    cambers : sequence of float
        Cambers [deg] of the added conditions (none by default).

    Returns
    -------
    pandas.DataFrame
        Columns ``condition`` (index, from 0), ``load`` [N], ``pressure``
        [kPa], ``tread_depth`` [mm], ``slip_angle`` [deg], ``speed`` [m/s],
        ``n_revolutions``, ``seed``, ``name``; and ``camber`` [deg] when
        ``cambers`` is given.

    Examples
    --------
    >>> design = campaign_design("small")
    >>> len(design), sorted(set(design["pressure"]))
    (15, [200.0, 220.0, 241.0])
    """
    if design == "default":
        loads = np.linspace(3600.0, 6700.0, 5)
        pressures, treads = [200.0, 220.0, 241.0], [2.0, 5.0, 8.0]
        slips, slip_loads, n_rev = np.arange(-5.0, 6.0), [3600.0, 5150.0, 6700.0], 20
    elif design == "small":
        loads = np.array([3600.0, 5150.0, 6700.0])
        pressures, treads = [200.0, 241.0], [2.0, 8.0]
        slips, slip_loads, n_rev = np.array([-4.0, 0.0, 4.0]), [5150.0], 8
    elif design == "quick":
        loads = np.array([3600.0, 5150.0, 6700.0])
        pressures, treads = [200.0, 220.0, 241.0], [2.0, 8.0]
        slips, slip_loads, n_rev = np.arange(-4.0, 5.0, 2.0), [5150.0], 8
    else:
        raise ValueError(f"unknown design {design!r}; choose one of {', '.join(DESIGNS)}")
    rows = [(f, p, t, 0.0) for f in loads for p in pressures for t in treads]
    rows += [(f, 220.0, 8.0, float(a)) for f in slip_loads for a in slips]
    rng = np.random.default_rng([seed, 1])
    speeds = rng.choice(SPEEDS, len(rows)) * KMH
    df = pd.DataFrame(rows, columns=["load", "pressure", "tread_depth", "slip_angle"])
    df.insert(0, "condition", np.arange(len(df)))
    df["speed"] = speeds
    df["n_revolutions"] = n_rev
    df["seed"] = rng.integers(0, 2**31 - 1, len(df))
    df["name"] = [
        f"{i:03d}_F{f:.0f}_p{p:.0f}_t{t:.0f}_a{a:+.0f}_v{v / KMH:.0f}"
        for i, (f, p, t, a), v in zip(range(len(rows)), rows, df["speed"].tolist(), strict=True)
    ]
    if len(cambers):
        middle = float(np.median(loads))
        c_rng = np.random.default_rng([seed, 2])
        extra = pd.DataFrame({
            "load": middle, "pressure": 220.0, "tread_depth": 8.0, "slip_angle": 0.0,
            "speed": c_rng.choice(SPEEDS, len(cambers)) * KMH, "n_revolutions": n_rev,
            "seed": c_rng.integers(0, 2**31 - 1, len(cambers)),
        })
        extra.insert(0, "condition", np.arange(len(df), len(df) + len(cambers)))
        extra["name"] = [
            f"{i:03d}_F{middle:.0f}_p220_t8_a+0_c{c:+.1f}_v{v / KMH:.0f}"
            for i, c, v in zip(extra["condition"], cambers, extra["speed"], strict=True)
        ]
        df["camber"] = 0.0
        extra["camber"] = np.asarray(cambers, dtype=np.float64)
        df = pd.concat([df, extra[df.columns]], ignore_index=True)
    return df


def write_campaign(
    outdir: str | os.PathLike[str],
    *,
    seed: int = 0,
    fmt: str = "parquet",
    design: str = "default",
    sample_rate: float = 10000.0,
    tire: TireParameters | None = None,
    sensor: SensorParameters | None = None,
    progress: bool | None = None,
    shoulders: ShoulderSensors | None = None,
    temperature: float = 25.0,
    cambers: Sequence[float] = (),
) -> list[Path]:
    """Simulate a campaign and write it as a folder of recordings.

    Parameters
    ----------
    outdir : path
        Folder to write (created if needed).
    seed : int
    fmt : {"parquet", "csv", "mf4", "tdms", "mat"}
        File format of the recordings.
    design : {"default", "small", "quick"}
        See :func:`campaign_design`.
    sample_rate : float
        [Hz].
    tire, sensor : optional
        Tyre and sensor parameters.
    progress : bool, optional
        Show a progress bar; default: when stderr is a terminal.
    shoulders : ShoulderSensors, optional
        Record the shoulder sensors too (at zero camber, as on a rig).
    temperature : float
        Sensor temperature on the rig [°C].
    cambers : sequence of float
        Cambers [deg] of added conditions (:func:`campaign_design`); every
        recording then states its camber (0 for the others) in its metadata.

    Returns
    -------
    list of pathlib.Path
        The recordings written, in condition order (``campaign.csv`` lists them).

    Examples
    --------
    >>> import tempfile
    >>> folder = tempfile.TemporaryDirectory()
    >>> paths = write_campaign(folder.name, design="small", sample_rate=5000.0, progress=False)
    >>> len(paths), paths[0].suffix, (Path(folder.name) / "campaign.csv").is_file()
    (15, '.parquet', True)
    >>> folder.cleanup()
    """
    from tqdm import tqdm

    from smarttire import io

    if fmt not in FORMATS:
        raise ValueError(f"unknown format {fmt!r}; choose one of {', '.join(FORMATS)}")
    design_df = campaign_design(design, seed, cambers)
    out = Path(outdir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise DataError(f"cannot create the campaign folder: {exc.strerror}", str(out)) from None
    show = sys.stderr.isatty() if progress is None else progress
    paths: list[Path] = []
    files: list[str] = []
    records = design_df.to_dict("records")
    for row in tqdm(records, disable=not show, desc="campaign", unit="rec"):
        rec = simulate_condition(
            float(row["load"]), float(row["pressure"]), float(row["tread_depth"]),
            float(row["slip_angle"]), float(row["speed"]), int(row["n_revolutions"]),
            sample_rate=sample_rate, tire=tire, sensor=sensor, seed=int(row["seed"]),
            shoulders=shoulders, temperature=temperature, camber=float(row.get("camber", 0.0)),
        )
        if "camber" in row:
            rec.metadata["camber"] = float(row["camber"])
        rec.metadata["campaign"] = {"design": design, "seed": int(seed),
                                    "condition": int(row["condition"])}
        path = out / f"{row['name']}.{fmt}"
        io.write(rec, path)
        paths.append(path)
        files.append(path.name)
    index = design_df.drop(columns=["name"]).assign(file=files)
    from smarttire.io._files import atomic_paths

    with atomic_paths(out / "campaign.csv") as (tmp,):
        index.to_csv(tmp, index=False)
    return paths


def campaign_outputs(outdir: str | os.PathLike[str], *, seed: int = 0, fmt: str = "parquet",
                     design: str = "default", cambers: Sequence[float] = ()
                     ) -> list[tuple[Path, str]]:
    """The files :func:`write_campaign` writes into ``outdir``, each with its kind
    (``"recording"``, ``"campaign index"``), for a check before any work."""
    names = campaign_design(design, seed, cambers)["name"]
    out = Path(outdir)
    return [*((out / f"{name}.{fmt}", "recording") for name in names),
            (out / "campaign.csv", "campaign index")]
