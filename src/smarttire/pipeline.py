"""The pipeline: campaign → calibrated model; recording → per-revolution table.

Chains the layers below it and holds no signal processing of its own. There
is one estimation path: every command runs the registry's methods
(:mod:`smarttire.estimators.base`) on the one front end
(:func:`smarttire.features.front_end`) through the one runner
(:class:`smarttire.estimators.runner.ModelRunner`):

- :func:`calibrate` fits every method the campaign supports, scores each by
  grouped cross-validation on held-out conditions
  (:mod:`smarttire.estimators.selection`), and chooses per quantity the
  lowest cross-validated error (or what ``use`` says); the model file holds
  them all, the choice and the scores;
- :func:`estimate` gives the per-revolution table of the contract;
- :func:`evaluate` sets that table against the recording's labels, in the
  paper's terms: load error in %, convergence in revolutions, slip angle error
  in degrees, and the σ coverage.
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from smarttire.constants import KMH, G
from smarttire.errors import DataError, MissingInputError
from smarttire.estimators import base, camber
from smarttire.estimators.model import OUTPUTS, CalibratedModel, TrackingSettings
from smarttire.estimators.runner import (
    ESTIMATE_COLUMNS,
    EXTRA_COLUMNS,
    FLAG_NO_PRESSURE,
    ModelRunner,
)
from smarttire.estimators.selection import (
    PAPER_CHOICE,
    WARMUP,
    cross_validate,
    fit_methods,
    with_noise_priors,
)
from smarttire.estimators.tracking import TrackerSettings
from smarttire.features import (
    WINDOW_CHANNELS,
    FeatureSettings,
    RevolutionData,
    WindowSettings,
    front_end,
)
from smarttire.flags import (
    FLAG_FALLBACK,
    FLAG_GAP,
    FLAG_NAN,
    FLAG_NO_EDGES,
    FLAG_OUT_OF_RANGE,
    FLAG_OUTLIER,
    FLAG_PERIOD,
    FLAG_SATURATION,
    FLAG_SPIKE,
)
from smarttire.io import read
from smarttire.io.chunked import iter_blocks
from smarttire.progress import staged
from smarttire.recording import CHANNEL_UNITS, Recording, notices
from smarttire.revolutions import lowest_level, radial_sign_note
from smarttire.streaming import StreamingEstimator
from smarttire.units import count, significant
from smarttire.units import interval as range_text

if TYPE_CHECKING:  # pandas is imported where a DataFrame is made: `estimate FILE` makes none
    import pandas as pd

__all__ = [
    "ESTIMATE_COLUMNS",
    "EXTRA_COLUMNS",
    "CampaignData",
    "Evaluation",
    "calibrate",
    "campaign_data",
    "campaign_features",
    "campaign_files",
    "estimate",
    "estimate_channels",
    "estimate_chunked",
    "estimate_chunked_result",
    "evaluate",
    "load_error_summary",
]

#: Tolerance of the convergence criterion (the paper's "predict the load within").
CONVERGENCE_TOLERANCE = 0.05
#: How fast a wheel's quasi-static load may wander [fraction of the mean load
#: per √s]: the random walk of the single-model load tracker, used only when
#: ``calibrate`` is given ``load_bandwidths=()`` (the default tracker is the
#: multiple-model one, :data:`LOAD_BANDWIDTHS`). Load transfer in braking and
#: cornering moves a wheel's load by 10-30 % within a second; those steps are
#: the change detector's (a CUSUM opens the gain). Between them, in steady
#: driving, the quasi-static load (weight, payload, aerodynamics) moves by far
#: less than this; the value sets the tracker's memory where the measurement
#: noise is what the data shows. The trade-off (``benchmarks/worlds.py
#: --bandwidths '' --load-walk``, 6 quick randomized worlds, measured before
#: the multiple-model tracker and the fallback): 2.63 % median load error at
#: 0.005, 2.54 % at 0.02, 2.59 % at 0.06 (1σ coverage 0.62, 0.62, 0.52): a
#: slower tracker averages the road better on a straight road and lags more at
#: load steps and transfers.
LOAD_WALK = 0.02
#: The bandwidths of the load tracker's multiple models [fraction of the mean
#: load per √s]: random walks from a wheel whose load hardly moves (0.1 %/√s)
#: to one whose load changes by tens of percent within a second (17 %/√s),
#: a factor of about 5.5 apart. The data choose among them, revolution by
#: revolution (:class:`~smarttire.estimators.multiple_model.MultipleModelTracker`);
#: an empty tuple gives the single random walk :data:`LOAD_WALK`. The figures
#: hardly depend on the grid (``benchmarks/worlds.py``): 3 models a decade
#: apart or 6 models half a decade apart change the median load error by
#: less than 0.05 percentage points.
LOAD_BANDWIDTHS = (0.001, 0.0055, 0.03, 0.17)
#: How many revolutions the load tracker's noise prior (the chosen method's
#: cross-validated residual) is worth. A rig has no road, so on a road that
#: residual is a floor, not an estimate: worth little, it gives way to the
#: noise the drive shows within a few revolutions (with 20, the tracker
#: trusted the first revolutions too much and left the 5 % band at
#: revolutions 20-40 of the demo's drives; with 2, it stays in).
LOAD_NOISE_WEIGHT = 2.0
#: The tread depth's random walk [mm per √s]: wear is about 1 mm per 10 000 km.
TREAD_WALK = 0.005

ProgressFactory = Callable[[Iterable[Any], int], Iterable[Any]]


# -- campaigns --------------------------------------------------------------------


def campaign_files(inputs: Sequence[str | os.PathLike[str]]) -> list[Path]:
    """Recording files of a campaign: files as given, folders expanded (sorted).

    A folder contributes every file of a supported format in it, except an
    index named ``campaign.*`` (the simulator's list of conditions).
    """
    from smarttire.io import FORMATS

    files: list[Path] = []
    for item in inputs:
        path = Path(item)
        if path.is_dir():
            found = sorted(
                p
                for p in path.iterdir()
                if p.is_file() and p.suffix.lower() in FORMATS and p.stem != "campaign"
            )
            if not found:
                raise DataError("the folder holds no recordings", str(path))
            files.extend(found)
        else:
            files.append(path)
    if not files:
        raise DataError("no recordings given")
    return files


#: The list of a campaign's recordings (``smarttire simulate campaign`` writes it last).
MANIFEST = "campaign.csv"


def campaign_notes(inputs: Sequence[str | os.PathLike[str]]) -> list[tuple[Path, str]]:
    """What may be missing from each campaign folder in ``inputs``: ``(folder, line)``.

    A folder with a :data:`MANIFEST` whose listed files are not all there is
    incomplete, and so may be one without a manifest (an interrupted
    ``smarttire simulate campaign`` writes none); each is named, so a model
    is never calibrated on part of a campaign without a word.
    """
    out: list[tuple[Path, str]] = []
    for item in inputs:
        folder = Path(item)
        if not folder.is_dir():
            continue
        manifest = folder / MANIFEST
        if not manifest.is_file():
            out.append((folder, f"no {MANIFEST} lists the campaign's recordings, so whether "
                                "it is complete cannot be told (an interrupted `smarttire "
                                "simulate campaign` leaves none)"))
            continue
        import pandas as pd

        try:
            listed = [str(f) for f in pd.read_csv(manifest, usecols=["file"])["file"]]
        except (ValueError, OSError, pd.errors.ParserError, pd.errors.EmptyDataError):
            out.append((folder, f"{MANIFEST} has no 'file' column of recordings: whether "
                                "the campaign is complete cannot be told"))
            continue
        missing = [f for f in listed if not (folder / Path(f).name).is_file()]
        if missing:
            shown = ", ".join(missing[:5]) + (", ..." if len(missing) > 5 else "")
            out.append((folder, f"incomplete campaign: {len(missing)} of {len(listed)} "
                                f"recordings that {MANIFEST} lists are missing ({shown})"))
    return out


@dataclass
class CampaignData:
    """The front end of every recording of a campaign, joined.

    Attributes
    ----------
    data : RevolutionData
        Features and windows; ``recording`` numbers the recordings.
    files : list of str
        Name of each recording.
    metadata : list of dict
        Each recording's metadata (tyre, sensor).
    sample_rates : list of float
        [Hz]
    radial_means : list of float
        Each recording's mean radial reading [m/s²] (NaN without one): what
        says an axis was mounted the other way round (:func:`radial_sign_note`).
    """

    data: RevolutionData
    files: list[str] = field(default_factory=list)
    metadata: list[dict[str, Any]] = field(default_factory=list)
    sample_rates: list[float] = field(default_factory=list)
    radial_means: list[float] = field(default_factory=list)

    @property
    def n_recordings(self) -> int:
        """Number of recordings."""
        return len(self.files)

    @property
    def table(self) -> pd.DataFrame:
        """The features as one table (no windows)."""
        return self.data.table


def campaign_data(
    campaign: Sequence[Recording | str | os.PathLike[str]],
    features: FeatureSettings | None = None,
    window: WindowSettings | None = None,
    progress: ProgressFactory | None = None,
    channels: Any = None,
) -> CampaignData:
    """The front end of every recording in ``campaign`` (recordings, files or folders).

    Files are read through the channel map ``channels`` when given
    (:func:`smarttire.io.read`).
    """
    items: list[Recording | Path] = []
    for item in campaign:
        if isinstance(item, Recording):
            items.append(item)
        else:
            items.extend(campaign_files([item]))
    iterator: Iterable[Recording | Path] = items
    if progress is not None:
        iterator = progress(items, len(items))
    parts, names, metas, rates, radial = [], [], [], [], []
    for i, item in enumerate(iterator):
        if isinstance(item, Recording):
            recording, name = item, str(item.metadata.get("scenario", f"recording {i}"))
        else:
            try:
                recording = read(item, channels)
            except DataError as exc:
                raise exc.with_source(str(item)) from None
            name = str(item)
        names.append(name)
        metas.append(dict(recording.metadata))
        rates.append(float(recording.sample_rate))
        radial.append(_mean_radial(recording))
        parts.append(front_end(recording, features, window))
    if not parts:
        raise DataError("the campaign holds no recordings")
    return CampaignData(RevolutionData.concat(parts), names, metas, rates, radial)


def _mean_radial(recording: Recording) -> float:
    """The radial reading's mean [m/s²] (NaN without one)."""
    acc = recording.acc_radial
    if acc is None or not np.size(acc):
        return math.nan
    with np.errstate(invalid="ignore"):
        return float(np.nanmean(acc)) if np.isfinite(acc).any() else math.nan


def campaign_features(
    campaign: Sequence[Recording | str | os.PathLike[str]],
    settings: FeatureSettings | None = None,
    progress: ProgressFactory | None = None,
    channels: Any = None,
) -> CampaignData:
    """:func:`campaign_data` (its ``table`` is the features of every revolution)."""
    return campaign_data(campaign, settings, None, progress, channels)


def _range(data: RevolutionData, name: str) -> list[float] | None:
    values = data.column(name)
    values = values[np.isfinite(values)]
    return [float(values.min()), float(values.max())] if values.size else None


def _circumference(data: RevolutionData) -> float | None:
    """Distance rolled per revolution [m], from the speed channel."""
    if "speed_channel" not in data.columns:
        return None
    d = data.column("speed_channel") * data.column("period")
    d = d[np.isfinite(d) & data.clean()]
    return float(np.median(d)) if d.size else None


def _what_each_lacks(skipped: Mapping[str, str], quantity: str) -> str:
    lines = [f"  {name}: {why}" for name, why in skipped.items()
             if base.get(name).quantity == quantity]
    return "\n".join(lines)


def calibrate(
    campaign: Sequence[Recording | str | os.PathLike[str]],
    features: FeatureSettings | None = None,
    *,
    window: WindowSettings | None = None,
    methods: str | Iterable[str] = "all",
    use: Mapping[str, str] | None = None,
    params: Mapping[str, Mapping[str, Any]] | None = None,
    progress: ProgressFactory | None = None,
    channels: Any = None,
    data: CampaignData | None = None,
    require_load: bool = True,
    load_walk: float = LOAD_WALK,
    load_bandwidths: Iterable[float] = LOAD_BANDWIDTHS,
) -> CalibratedModel:
    """Fit every method a campaign supports and choose per quantity by cross-validation.

    Parameters
    ----------
    campaign : sequence of Recording, file or folder
        Recordings at known conditions, with ``load`` and ``pressure`` (column
        or constant) at least; ``slip_angle`` and ``tread_depth`` labels add
        the slip angle and tread depth methods.
    features : FeatureSettings, optional
        The front end's settings (stored in the model).
    window : WindowSettings, optional
        The windows of signal the shape-based methods read.
    methods : str or iterable of str
        Candidate methods: registered names, ``"a,b"``, or ``"all"``.
    use : mapping, optional
        Output → method, overriding the cross-validated choice
        (``{"load": "deflection_rls"}``).
    params : mapping, optional
        Options per method.
    progress : callable, optional
        ``progress(iterable, total)`` wrapping the loops over the recordings
        (their front end), the methods (fitting) and the cross-validation's
        folds; one of :func:`smarttire.progress.progress_factory` names each
        in its label.
    channels : channel map or its TOML path, optional
        For campaign files in a logger's own channel names and units.
    data : CampaignData, optional
        The campaign's front end, when the caller has it already.
    require_load : bool
        Raise when load methods were asked for and none can be fitted (True:
        a model for ``estimate``; ``compare`` runs whatever fits).
    load_walk : float
        The quasi-static load's random walk [fraction of the mean load per
        √s], the single-model load tracker's process noise (:data:`LOAD_WALK`),
        used when ``load_bandwidths`` is empty.
    load_bandwidths : iterable of float
        The multiple-model load tracker's random walks [fraction of the mean
        load per √s] (:data:`LOAD_BANDWIDTHS`); empty: one random walk.

    Returns
    -------
    CalibratedModel

    Raises
    ------
    MissingInputError
        If no load method can be fitted; the message lists what each lacks.
    KeyError
        For an unknown method name in ``methods`` or ``use``.
    DataError
        If ``use`` names a method that could not be fitted.

    Examples
    --------
    A small simulated campaign (15 conditions, :mod:`smarttire.sample_data`);
    a real one is a folder of recordings, ``calibrate(["campaign/"])``.

    >>> from smarttire import sample_data
    >>> model = calibrate(sample_data.campaign())
    >>> sorted(model.chosen)
    ['load', 'load_contact_length', 'slip_angle', 'tread_depth']
    >>> model.chosen["load"] in model.methods
    True
    """
    features = features or FeatureSettings()
    window = window or WindowSettings()
    names = base.parse_methods(methods)
    if data is None:
        data = campaign_data(campaign, features, window, staged(progress, "front end"),
                             channels)
    rd = data.data
    if len(rd) == 0:
        means = [m for m in data.radial_means if m == m]
        raise MissingInputError(
            f"no complete revolution in any of the campaign's {data.n_recordings} "
            "recording(s): a rig's conditions must run the wheel at a speed whose radial "
            f"level v²/R is over {lowest_level() / G:.0f} g"
            + radial_sign_note(float(np.median(means)) if means else math.nan))
    # A campaign with camber conditions: the slip angle methods fit and are
    # scored at zero camber; camber's share is measured on the rest below.
    rd_fit = camber.hide_cambered_slip(rd)
    wants_load = any(base.get(n).quantity == "load" for n in names)
    fitted, skipped = {}, {}
    # one method at a time, so that a progress bar moves as each is fitted
    fitting = names if progress is None else staged(progress, "fitting")(names, len(names))
    for name in fitting:
        one, why = fit_methods(rd_fit, [name], params)
        fitted.update(one)
        skipped.update(why)
    if require_load and wants_load and not any(e.quantity == "load" for e in fitted.values()):
        missing = [n for n in ("load", "pressure") if not rd.has(n)]
        raise MissingInputError(
            "no load method can be fitted on this campaign"
            + (f" (it has no {' and no '.join(map(repr, missing))}: a column or a metadata "
               "constant in each recording)" if missing else "")
            + ":\n" + _what_each_lacks(skipped, "load")
        )
    mean_load = float(np.nanmean(rd.column("load"))) if rd.has("load") else 1.0
    tread_range = _range(rd, "tread_depth")
    bandwidths = tuple(float(b) for b in load_bandwidths)
    tracking = TrackingSettings(
        load=TrackerSettings(
            process_noise=(load_walk * mean_load) ** 2,
            process_noises=tuple((b * mean_load) ** 2 for b in bandwidths),
            noise_weight=LOAD_NOISE_WEIGHT if bandwidths else TrackerSettings.noise_weight,
        ),
        tread_depth=TrackerSettings(
            process_noise=TREAD_WALK**2, lower=0.0,
            upper=tread_range[1] if tread_range else float("inf"),
        ),
        initial_tread_depth=float(np.mean(tread_range)) if tread_range else None,
    )
    selection = cross_validate(rd_fit, list(fitted), tracking, params,
                               progress=staged(progress, "cross-validation"))
    chosen: dict[str, str] = {}
    for output, quantity in OUTPUTS.items():
        if output == "load_contact_length":
            if "contact_length_rls" in fitted:
                chosen[output] = "contact_length_rls"
            continue
        pick = selection.chosen.get(output)
        if pick is None or pick not in fitted:
            default = PAPER_CHOICE[output]
            pick = default if default in fitted else next(
                (n for n, e in fitted.items() if e.quantity == quantity
                 and (e.depends_on is None or e.depends_on in chosen)), None)
        if pick is not None:
            chosen[output] = pick
    for output, name in (use or {}).items():
        if output not in OUTPUTS:
            raise KeyError(f"unknown output {output!r}; choose from {', '.join(OUTPUTS)}")
        base.get(name)
        if name not in fitted:
            raise DataError(
                f"--use {output}={name}: {name} was not fitted"
                + (f" ({skipped[name]})" if name in skipped else "")
                + f"; fitted: {', '.join(fitted)}"
            )
        if fitted[name].quantity != OUTPUTS[output]:
            raise DataError(f"--use {output}={name}: {name} estimates "
                            f"{fitted[name].quantity}, not {OUTPUTS[output]}")
        chosen[output] = name
    if chosen.get("load") and fitted[chosen["load"]].depends_on == "tread_depth" and \
            "tread_depth" not in chosen:
        raise DataError(f"the load method {chosen['load']} needs a tread depth method")
    tracking = with_noise_priors(tracking, selection, chosen)
    scores = {}
    for name, score in selection.scores.items():
        scores[name] = {**score, "chosen": name in chosen.values()}
    meta = data.metadata[0] if data.metadata else {}
    campaign_info: dict[str, Any] = {
        "n_recordings": data.n_recordings,
        "n_revolutions": len(rd),
        "n_clean_revolutions": int(np.sum((np.array(rd.flags()) == "") & rd.clean())),
        "range": {
            name: rng
            for name in ("load", "pressure", "tread_depth", "slip_angle", "speed", "camber")
            if (rng := _range(rd, name)) is not None
        },
        "files": [os.path.basename(f) for f in data.files],
        "tire": meta.get("tire"),
        "sensor": meta.get("sensor"),
        "sample_rate": float(np.median(data.sample_rates)) if data.sample_rates else None,
    }
    failures = {n: f"failed in cross-validation: {why}" for n, why in selection.failures.items()
                if n in fitted and n not in selection.scores}
    return CalibratedModel(
        methods=fitted,
        chosen=chosen,
        features=features,
        window=window,
        tracking=tracking,
        rolling_circumference=_circumference(rd),
        campaign=campaign_info,
        selection=scores,
        skipped={**skipped, **failures},
        camber=camber.fit_camber_terms(fitted, rd),
    )


# -- estimation -------------------------------------------------------------------

#: Likely causes of a flag that marks most revolutions of a drive.
_FLAG_CAUSES = {
    FLAG_SATURATION: "the sensor range in the metadata (or the channel map's [sensor] range) "
                  "is below the signal's peaks: check it",
    FLAG_GAP: "time stamps with gaps: check the logger's sample rate and dropped frames",
    FLAG_PERIOD: "patches missed or invented: check the sample rate and the radial channel",
    FLAG_NO_EDGES: "no contact edges on the tangential axis: check the channel map's axes "
                "and signs",
    FLAG_NAN: "NaN samples on an axis",
    FLAG_SPIKE: "spikes on an axis: check the sensor's wiring and mounting",
    FLAG_OUT_OF_RANGE: "the drive is outside what the campaign saw (load, pressure or slip "
                    "angle)",
    FLAG_OUTLIER: "the load tracker refused most measurements: the model may not fit this "
               "tyre or sensor",
    FLAG_FALLBACK: "the chosen load method's sensor axis was lost on them (NaN or saturated), "
                "and a method on another axis measured the load",
}


#: Flags whose count the runner warns about itself (:meth:`ModelRunner.input_warnings`).
_OWN_WARNING = {FLAG_NO_PRESSURE}


def flag_counts(flags: Iterable[str], counts: dict[str, int] | None = None) -> dict[str, int]:
    """Revolutions carrying each flag (a flag family such as ``saturation_radial``
    counted once, as ``saturation``), added to ``counts`` when given."""
    counts = {} if counts is None else counts
    for text in flags:
        if not text:
            continue
        for item in {f.split("_", 1)[0] if f.split("_", 1)[0] in _FLAG_CAUSES else f
                     for f in str(text).split(",") if f and f not in _OWN_WARNING}:
            counts[item] = counts.get(item, 0) + 1
    return counts


def _acc_peak(recording: Recording) -> float:
    """Largest magnitude of the radial and tangential readings [m/s²]."""
    return max((float(np.nanmax(np.abs(recording[c]))) for c in
                ("acc_radial", "acc_tangential") if c in recording and recording[c].size),
               default=np.nan)


def flag_warning(flags: Sequence[str], recording: Recording,
                 model: CalibratedModel | None = None) -> str | None:
    """One line when more than half the revolutions carry the same flag, with its likely
    cause (under ``model``: a size prior's ranges are its grid's, not a campaign's)."""
    return flag_line(flag_counts(flags), len(flags), recording.metadata,
                     lambda: _acc_peak(recording), model)


def flag_line(counts: Mapping[str, int], n: int, metadata: Mapping[str, Any],
              peak: Callable[[], float], model: CalibratedModel | None = None) -> str | None:
    """:func:`flag_warning` from the flag counts of ``n`` revolutions, the recording's
    metadata and ``peak()``, its largest radial or tangential reading [m/s²]."""
    if n == 0 or not counts:
        return None
    # On a tie the cause comes before its consequence (saturation before fallback).
    order = list(_FLAG_CAUSES)
    flag, count = max(counts.items(), key=lambda kv: (
        kv[1], -order.index(kv[0]) if kv[0] in order else -len(order)))
    if count <= n / 2:
        return None
    cause = _FLAG_CAUSES.get(flag, "")
    if flag == FLAG_OUT_OF_RANGE and model is not None and model_origin(model) == "prior":
        cause = ("the drive is outside the size prior's grid of conditions (load, pressure "
                 "or slip angle), where its model extrapolates")
    if flag == "saturation":
        sensor = metadata.get("sensor") or {}
        rng = sensor.get("range") if isinstance(sensor, dict) else None
        if rng:
            cause = (f"range {float(rng):g} g is at or below the signal's peaks of "
                     f"{peak() / G:.0f} g: check [sensor] range in the channel map or "
                     "the metadata")
    return f"{count} of {n} revolutions flagged {flag}: {cause}"


def model_origin(model: CalibratedModel) -> str:
    """What ``model`` was calibrated on, as its file says: ``"prior"`` (``calibrate
    --prior``: ``campaign.prior`` holds the tyre, its ranges are the size prior's
    grid of predicted conditions, no recording) or ``"campaign"`` (a rig campaign's
    recordings). Either may since have been refined in service
    (``calibrate-in-service``: ``campaign.in_service``, see :func:`refined_in_service`)."""
    return "prior" if isinstance(model.campaign.get("prior"), Mapping) else "campaign"


def refined_in_service(model: CalibratedModel) -> bool:
    """Whether ``calibrate-in-service`` refined ``model`` (``campaign.in_service``)."""
    return isinstance(model.campaign.get("in_service"), Mapping)


def origin_lines(model: CalibratedModel) -> list[str]:
    """What ``model`` was calibrated on, in a few lines for ``info`` and the report.

    A campaign: its recordings and revolutions; a size prior: the tyre, and
    that its methods are fitted on the prior's predicted grid with the error
    measured on held-out worlds; a refinement in service: the wheel, the
    drive, the load's gain and offset and the expected error before and after.
    """
    campaign = model.campaign
    lines = []
    if model_origin(model) == "prior":
        prior = campaign["prior"]
        pressure = prior.get("pressure")
        lines.append(
            f"size prior for {prior.get('designation', '?')}"
            + (f" at {range_text(pressure, pressure, 'kPa')}"
               if isinstance(pressure, int | float) else "")
            + ": no campaign of this tyre; the methods are fitted on the prior's predicted "
            "grid of conditions"
            + (f" (the prior is fitted on the rig campaigns of "
               f"{count(prior['n_fit_worlds'], 'world')})"
               if isinstance(prior.get("n_fit_worlds"), int) else "")
            + (f", its expected error measured on "
               f"{count(prior['n_held_out_worlds'], 'held-out world')}"
               if isinstance(prior.get("n_held_out_worlds"), int) else ""))
    else:
        n_rec, n_rev = campaign.get("n_recordings"), campaign.get("n_revolutions")
        clean = campaign.get("n_clean_revolutions")
        lines.append(
            "campaign: "
            + (count(n_rec, "recording") if isinstance(n_rec, int) else "? recordings")
            + (f", {clean} clean revolutions of {n_rev}" if isinstance(n_rev, int)
               and isinstance(clean, int) else ""))
    if refined_in_service(model):
        info = campaign["in_service"]
        wheel = f" wheel {info['wheel']}" if info.get("wheel") else ""
        seconds = info.get("duration")
        over = (f" over {range_text(seconds, seconds)} s of one drive"
                if isinstance(seconds, int | float) else "")
        line = f"refined in service (calibrate-in-service) on{wheel}{over}"
        gain, offset = info.get("gain"), info.get("offset")
        if isinstance(gain, int | float) and isinstance(offset, int | float):
            shift = f"{offset:+.0f}"
            line += f": load gain {gain:.4f}, offset {'0' if int(shift) == 0 else shift} N"
        before, after = info.get("load_error_before"), info.get("load_error_after")
        if isinstance(before, int | float) and isinstance(after, int | float):
            line += (f"; expected load error {significant(before)} % before, "
                     f"{significant(after)} % after")
        lines.append(line)
    return lines


def ranges_heading(model: CalibratedModel) -> str:
    """Whose ``campaign.range`` the model holds, as a heading."""
    if model_origin(model) == "prior":
        return "the size prior's grid of conditions (predicted, not measured)"
    return "ranges seen by the campaign"


def selection_heading(model: CalibratedModel) -> str:
    """What the model's ``selection`` scores are, as a heading: a cross-validation
    on held-out campaign conditions, or why there is none, or the prior's error."""
    refined = (f"; the load method's ({model.chosen.get('load')}) is the refinement's in "
               "service" if refined_in_service(model) else "")
    if model_origin(model) == "prior":
        return ("expected error of the size prior, measured on held-out worlds (held out: "
                f"worlds, not conditions of this tyre; '-': not measured){refined}")
    if refined:
        return f"cross-validation on held-out campaign conditions{refined}"
    if not model.selection:
        return ("cross-validation: not run, the campaign has fewer than two distinct "
                "conditions (whole conditions are held out): no method is scored, each "
                "quantity takes the paper's method where it was fitted, else the first")
    return "cross-validation on held-out campaign conditions"


def _no_noise_prior(model: CalibratedModel) -> str:
    """Why the model has no noise prior for the load tracker (its measurement
    noise comes from the chosen load method's cross-validation)."""
    learned = "the noise is learned from the first revolutions of the drive instead"
    if not model.selection:
        n = model.campaign.get("n_recordings")
        held = (f"its campaign of {count(int(n), 'recording')}" if isinstance(n, int)
                else "its campaign")
        return (f"the model has no noise prior for the load tracker: {held} has fewer than "
                "two distinct conditions, so calibrate could not cross-validate (whole "
                f"conditions are held out), and the noise prior comes from that: {learned}; "
                "calibrate on several conditions (loads, pressures) to have one")
    name = model.chosen.get("load", "")
    if name not in model.selection:
        return (f"the model has no noise prior for the load tracker: its load method {name} "
                f"was not scored by the cross-validation, where the prior comes from: "
                f"{learned}")
    return ("the model has no noise prior for the load tracker (calibrated before the "
            f"cross-validation set one): {learned}; rebuild it with smarttire calibrate to "
            "have one")


def world_warnings(recording: Recording, model: CalibratedModel,
                   data: RevolutionData) -> list[str]:
    """Where the drive differs from what the model was calibrated on (one line each)."""
    ranges = {name: _finite_range(data.column(name)) for name in ("pressure", "speed")}
    return world_lines(recording.sample_rate, recording.metadata, model, ranges,
                       has_camber=recording.has("camber"))


def _finite_range(values: np.ndarray) -> tuple[float, float] | None:
    values = values[np.isfinite(values)]
    return (float(values.min()), float(values.max())) if values.size else None


def world_lines(sample_rate: float, metadata: Mapping[str, Any], model: CalibratedModel,
                ranges: Mapping[str, tuple[float, float] | None], *,
                has_camber: bool = False) -> list[str]:
    """:func:`world_warnings` from the drive's sample rate [Hz], metadata, the
    range (min, max) of its revolutions' ``pressure`` [kPa] and ``speed`` [m/s],
    and whether it gives its camber (a column or a metadata constant)."""
    out: list[str] = []
    out += _camber_lines(metadata, model, has_camber)
    campaign = model.campaign
    tire = campaign.get("tire") or {}
    drive_tire = metadata.get("tire") or {}
    if isinstance(tire, dict) and isinstance(drive_tire, dict):
        a, b = tire.get("size"), drive_tire.get("size")
        if a and b and a != b:
            out.append(f"the model is the size prior's for a {a} tyre, this drive is a {b}"
                       if model_origin(model) == "prior" else
                       f"the model was calibrated on a {a} tyre, this drive is a {b}")
        elif a and not b:
            out.append(f"the drive gives no tyre size (no tire.size in its metadata): "
                       f"whether it is the {a} tyre of the model could not be checked")
    rate = campaign.get("sample_rate")
    if rate and sample_rate and not 0.5 <= sample_rate / rate <= 2.0:
        out.append(f"the sample rate {sample_rate:g} Hz is more than 2x away from "
                   f"the campaign's {rate:g} Hz: the contact length and windows differ")
    rng = campaign.get("range", {})
    for name, unit in (("pressure", "kPa"), ("speed", "m/s")):
        seen = ranges.get(name)
        if name in rng and seen is not None:
            lo, hi = rng[name]
            vmin, vmax = seen
            span = max(hi - lo, 1e-9)
            if vmin < lo - 0.05 * span or vmax > hi + 0.05 * span:
                given, known = range_text(vmin, vmax, unit), range_text(lo, hi, unit)
                out.append(f"{name} {given} leaves the {known} of the size prior's grid (the "
                           "conditions its model was fitted on: it has no campaign, and "
                           "extrapolates)" if model_origin(model) == "prior" else
                           f"{name} {given} leaves the campaign's {known}")
    if model.tracking.load.measurement_noise is None and model.chosen.get("load"):
        out.append(_no_noise_prior(model))
    return out


def _camber_lines(metadata: Mapping[str, Any], model: CalibratedModel,
                  has_camber: bool) -> list[str]:
    """What the slip angle makes of the drive's camber, when it matters."""
    slip = model.chosen.get("slip_angle")
    if slip is None:
        return []
    term = model.camber.get(slip)
    declared = metadata.get("camber")
    if term is None and isinstance(declared, int | float) and abs(declared) > camber.TOLERANCE:
        return [f"the drive's camber is {declared:g} deg and the campaign had none: the "
                "slip angle carries camber's share (a rig campaign with camber conditions "
                "measures it, and estimate then takes it out)"]
    if term is not None and not has_camber:
        return [f"the model takes camber's share out of the slip angle "
                f"({term['per_degree']:.3g} deg per deg), but this drive gives no camber: "
                "none is taken out (give it as a 'camber' column or metadata constant [deg])"]
    return []


#: Channels :func:`estimate` reads from a recording besides the required ones:
#: the acceleration axes, and the inputs (the labels are not read).
ESTIMATE_INPUT_CHANNELS = (*WINDOW_CHANNELS, "pressure", "speed", "temperature", "camber")


def estimate_channels(model: CalibratedModel, method: str | None = None) -> tuple[str, ...]:
    """The channels a recording needs to be read with for :func:`estimate`.

    :data:`ESTIMATE_INPUT_CHANNELS` and every input the chosen methods (and
    ``method``) and the load fallbacks that stand in for them
    (:meth:`ModelRunner.load_fallbacks`) name, except the quantity each is fed
    by the trackers: the labels (``load``, ``slip_angle``, ``tread_depth``,
    ...) are left in the file, which saves reading them and averaging them
    per revolution.
    """
    names = set(model.chosen.values()) | ({method} if method else set())
    names |= set(ModelRunner(model, _check_method(model, method)).fallbacks)
    inputs = [i for name in sorted(names) if name in model.methods
              for i in model.methods[name].required_inputs()
              if i != model.methods[name].depends_on]
    return tuple(dict.fromkeys([*ESTIMATE_INPUT_CHANNELS, *inputs]))


def with_pressure(recording: Recording,
                  pressure: float | None) -> tuple[Recording, list[str]]:
    """``recording`` with the constant inflation ``pressure`` [kPa] (``--pressure``)
    where it has none, and the warnings.

    A recording with a pressure of its own (a channel or a metadata constant)
    keeps it, and a warning says that ``pressure`` is not used.
    """
    if pressure is None:
        return recording, []
    own = _own_pressure(recording)
    if own is not None:
        return recording, [own.format(pressure=pressure)]
    metadata = {**recording.metadata, "pressure": float(pressure)}
    return Recording(recording.channels, recording.sample_rate, metadata,
                     [*recording.history, f"pressure constant {pressure:g} kPa (--pressure)"]), []


def _own_pressure(recording: Recording) -> str | None:
    """The warning of a ``--pressure`` that ``recording`` does not need (with a
    ``{pressure}`` field), None when it has no pressure of its own."""
    if "pressure" in recording.channels:
        what = "a pressure channel"
    elif recording.constant("pressure") is not None:
        what = f"the pressure constant {recording.constant('pressure'):g} kPa"
    else:
        return None
    return "--pressure {pressure:g} kPa is not used: the recording has " + what


#: The error of a recording without a pressure, which every load method needs.
NO_PRESSURE = ("no 'pressure' (neither a column nor a metadata constant): the load "
               "models need the inflation pressure [kPa] (give --pressure 2.2bar, a "
               "pressure column, or a `pressure` constant in the sidecar NAME.json)")
#: The warning of a recording without a revolution.
NO_REVOLUTION = ("no complete revolution found (a recording needs at least three contact "
                 "patches, about two revolutions, each at a speed whose radial level v²/R is "
                 f"over {lowest_level() / G:.0f} g: about "
                 f"{math.sqrt(lowest_level() * 0.35) / KMH:.0f} km/h on a 0.35 m radius; "
                 "slower, gravity's dips cannot be told from a patch)")


@dataclass
class TableSummary:
    """What a per-revolution table holds, counted as its rows come (for a table
    written block by block that is never whole in memory).

    Attributes
    ----------
    n_revolutions, n_flagged : int
        Rows, and rows with a flag.
    time_first, time_last : float
        ``time`` of the first and the last row [s] (NaN before any).
    flag_counts : dict of str to int
        Revolutions per flag (:func:`flag_counts`).
    ranges : dict
        (min, max) of the finite ``pressure`` [kPa] and ``speed`` [m/s].
    """

    n_revolutions: int = 0
    n_flagged: int = 0
    time_first: float = float("nan")
    time_last: float = float("nan")
    flag_counts: dict[str, int] = field(default_factory=dict)
    ranges: dict[str, tuple[float, float] | None] = field(
        default_factory=lambda: {"pressure": None, "speed": None})
    _sums: dict[str, list[float]] = field(
        default_factory=lambda: {"load": [0.0, 0], "slip_angle": [0.0, 0]})

    @classmethod
    def of(cls, table: pd.DataFrame | Columns) -> TableSummary:
        """The summary of a whole table."""
        summary = cls()
        summary.add(table)
        return summary

    def add(self, table: pd.DataFrame | Columns) -> None:
        """Count the rows of ``table`` (the next rows of the table, in order): a
        DataFrame or a block of columns (:data:`Columns`)."""
        n = n_rows(table)
        if n == 0:
            return
        flags = [str(f) for f in table["flags"]]
        self.n_revolutions += n
        self.n_flagged += sum(1 for f in flags if f)
        flag_counts(flags, self.flag_counts)
        time = np.asarray(table["time"], dtype=np.float64)
        if self.n_revolutions == n:
            self.time_first = float(time[0])
        self.time_last = float(time[-1])
        for name in self.ranges:
            if name in table:
                new = _finite_range(np.asarray(table[name], dtype=np.float64))
                old = self.ranges[name]
                if new is not None:
                    self.ranges[name] = new if old is None else (
                        min(old[0], new[0]), max(old[1], new[1]))
        for name, acc in self._sums.items():
            values = np.asarray(table[name], dtype=np.float64)
            ok = np.isfinite(values)
            acc[0] += float(values[ok].sum())
            acc[1] += int(ok.sum())

    @property
    def duration(self) -> float:
        """From the first revolution's time to the last's [s] (0 for one, NaN for none)."""
        if self.n_revolutions == 0:
            return float("nan")
        return self.time_last - self.time_first

    def mean(self, name: str) -> float:
        """Mean of the finite values of ``load`` [N] or ``slip_angle`` [deg] (NaN if none)."""
        total, n = self._sums[name]
        return total / n if n else float("nan")


#: A block of the per-revolution table as columns: each column's name to its
#: values, one per revolution, in the table's order (numbers as float64 arrays,
#: ``revolution`` as int64, ``flags`` as a list of str). What
#: :func:`estimate_chunked_result` hands a ``column_sink``, and what
#: :class:`smarttire.io.tables.TableWriter` writes without pandas.
Columns = Mapping[str, Any]


def n_rows(table: pd.DataFrame | Columns) -> int:
    """Rows of a DataFrame or of a block of :data:`Columns`."""
    if isinstance(table, Mapping):
        return len(next(iter(table.values()))) if table else 0
    return len(table)


def columns_of(rows: Sequence[Mapping[str, Any]], names: Sequence[str]) -> dict[str, Any]:
    """The streaming estimator's rows (dicts of plain values) as :data:`Columns`,
    with the dtypes :class:`pandas.DataFrame` gives the same rows (a column a
    row lacks is NaN there, or empty for ``flags``)."""
    out: dict[str, Any] = {}
    for name in names:
        if name == "flags":
            out[name] = [str(row.get(name, "")) for row in rows]
            continue
        values = [row.get(name, np.nan) for row in rows]
        if name == "revolution" and all(isinstance(v, int | np.integer) for v in values):
            out[name] = np.array(values, dtype=np.int64)
        else:
            out[name] = np.array(values, dtype=np.float64)
    return out


class EstimateResult:
    """What :func:`estimate` gives: the table, what could not be computed, and
    the front end's revolutions it came from (with the labels' means).

    When :func:`estimate_chunked_result` wrote the rows to a sink, ``table``
    has the columns and no rows, and ``table_summary`` counts what was written.

    Parameters
    ----------
    table : pandas.DataFrame or Columns
        The per-revolution table. Given as columns, the DataFrame is made (and
        pandas imported) only when ``table`` is first asked for.
    warnings : list of str
    data : RevolutionData
    table_summary : TableSummary, optional
        Counted from ``table`` when not given.
    """

    def __init__(self, table: pd.DataFrame | Columns, warnings: list[str] | None = None,
                 data: RevolutionData | None = None,
                 table_summary: TableSummary | None = None) -> None:
        self._table = table
        self.warnings = [] if warnings is None else warnings
        self.data = RevolutionData() if data is None else data
        self.table_summary = TableSummary.of(table) if table_summary is None else table_summary

    @property
    def table(self) -> pd.DataFrame:
        """The per-revolution table (a DataFrame)."""
        if isinstance(self._table, Mapping):
            import pandas as pd

            self._table = pd.DataFrame(dict(self._table))
        return self._table

    @table.setter
    def table(self, value: pd.DataFrame) -> None:
        self._table = value

    def __repr__(self) -> str:
        return (f"EstimateResult({self.n_revolutions} revolutions, {self.n_flagged} "
                f"flagged, {len(self.warnings)} warnings)")

    @property
    def features(self) -> pd.DataFrame:
        """The front end's feature table (labels' means included)."""
        return self.data.table

    @property
    def n_revolutions(self) -> int:
        """Revolutions estimated (written to the sink, or in ``table``)."""
        assert self.table_summary is not None
        return self.table_summary.n_revolutions

    @property
    def n_flagged(self) -> int:
        """Revolutions with a flag."""
        assert self.table_summary is not None
        return self.table_summary.n_flagged


def estimate(
    recording: Recording, model: CalibratedModel, method: str | None = None
) -> EstimateResult:
    """The per-revolution table of ``recording`` under ``model``.

    Returns the contract's columns (:data:`ESTIMATE_COLUMNS`) and a few more
    (:data:`EXTRA_COLUMNS`); a column the data cannot give is present and NaN,
    and a warning says why.

    ``method`` names a fitted method to fill its quantity's column instead of
    the model's choice.

    Raises
    ------
    MissingInputError
        If the recording has no pressure (column or constant): the load
        methods need it; or if ``method`` is not in the model.

    Examples
    --------
    >>> from smarttire import sample_data
    >>> result = estimate(sample_data.drive(), sample_data.model())
    >>> table = result.table
    >>> {"time", "load", "load_std", "slip_angle", "flags"} <= set(table.columns)
    True
    >>> error = abs(table["load"] / 5000.0 - 1.0)   # the drive's load is 5 kN
    >>> bool(error.median() < 0.03)
    True
    """
    if not recording.has("pressure"):
        raise MissingInputError(NO_PRESSURE)
    override = _check_method(model, method)
    runner = ModelRunner(model, override)
    data = front_end(recording, model.features, model.window, model.rolling_circumference,
                     window_channels=runner.window_channels)
    has_lateral = recording.acc_lateral is not None
    warnings = runner.warnings(has_lateral)
    if len(data) == 0:
        warnings.insert(0, NO_REVOLUTION + radial_sign_note(_mean_radial(recording)))
    warnings += world_warnings(recording, model, data)
    warnings = notices(recording.history) + warnings
    columns = runner.process(data, has_lateral)
    warnings += runner.input_warnings()
    flag_note = flag_warning(columns["flags"], recording, model)
    if flag_note is not None:
        warnings.append(flag_note)
    import pandas as pd  # the in-memory estimate's table is a DataFrame

    table = pd.DataFrame(columns)
    if method is not None:
        warnings.append(f"the {model.methods[method].quantity} column is from method {method}")
    warnings += _outlier_warning(runner)
    return EstimateResult(table, warnings, data)


def _outlier_warning(runner: ModelRunner) -> list[str]:
    """A line when the load tracker refused most revolutions."""
    if not (runner.n_processed and runner.n_outliers > 0.5 * runner.n_processed):
        return []
    tracker = runner.load_tracker
    return [
        f"{runner.n_outliers} of {runner.n_processed} revolutions refused by the load "
        f"tracker's gate (flag outlier_load; mean normalised innovation² of the "
        f"accepted ones {tracker.nis_mean:.3g}, 1 when the model fits; learned "
        f"per-revolution σ {tracker.measurement_std:.4g} N): the model may not fit "
        "this tyre or sensor"
    ]


def _check_method(model: CalibratedModel, method: str | None) -> dict[str, str] | None:
    """The runner's override for ``method`` (None for the model's choice).

    Raises
    ------
    MissingInputError
        If ``method`` is not in the model.
    """
    if method is None:
        return None
    if method not in model.methods:
        raise MissingInputError(
            f"method {method!r} is not in the model file (fitted: "
            f"{', '.join(model.methods)})"
            + (f"; {model.skipped[method]}" if method in model.skipped else "")
        )
    return {model.methods[method].quantity: method}


def estimate_chunked(
    path: str | os.PathLike[str],
    model: CalibratedModel,
    block_samples: int | None = None,
    channels: Any = None,
    *,
    method: str | None = None,
) -> pd.DataFrame:
    """The per-revolution table of a recording file, read block by block.

    Gives the table of ``smarttire.pipeline.estimate(smarttire.read(path),
    model).table``, with peak memory set by ``block_samples``, not by the
    file's length: the blocks go through the streaming estimator
    (:class:`~smarttire.streaming.StreamingEstimator`), which keeps about one
    revolution of samples between blocks and runs the same front end and
    methods on them.

    Parameters
    ----------
    path : str or path-like
        Any supported recording file.
    model : CalibratedModel
    block_samples : int
        Samples read at a time (default :data:`~smarttire.io.chunked.DEFAULT_BLOCK_SAMPLES`).
    channels : ChannelMap or str or path-like, optional
        A channel map or its TOML file.
    method : str, optional
        As for :func:`estimate`.

    Returns
    -------
    pandas.DataFrame
        The contract's per-revolution table (:data:`smarttire.pipeline.ESTIMATE_COLUMNS`
        and the extra columns).

    Raises
    ------
    MissingInputError
        If the recording has no pressure (column or constant).
    DataError
        If the file cannot be read (naming it).

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import smarttire
    >>> from smarttire import sample_data
    >>> folder = tempfile.TemporaryDirectory()
    >>> path = Path(folder.name) / "drive.parquet"
    >>> _ = smarttire.write(sample_data.drive(), path)
    >>> table = estimate_chunked(path, sample_data.model(), block_samples=4096)
    >>> whole = estimate(smarttire.read(path), sample_data.model()).table
    >>> len(table) == len(whole), bool(np.allclose(table["load"], whole["load"]))
    (True, True)
    >>> folder.cleanup()
    """
    return estimate_chunked_result(path, model, block_samples, channels, method=method).table


#: Samples read at a time by :func:`estimate_chunked_result` (about 13 s at
#: 10 kHz): small enough that a block's working arrays stay a few tens of MB,
#: large enough that the per-block cost of reading and segmenting is small.
CHUNK_SAMPLES = 1 << 17


def estimate_chunked_result(
    path: str | os.PathLike[str],
    model: CalibratedModel,
    block_samples: int | None = None,
    channels: Any = None,
    *,
    method: str | None = None,
    sink: Callable[[pd.DataFrame], None] | None = None,
    progress: ProgressFactory | None = None,
    column_sink: Callable[[Columns], None] | None = None,
    pressure: float | None = None,
) -> EstimateResult:
    """:func:`estimate_chunked` with the warnings and a summary (an ``EstimateResult``).

    The warnings are :func:`estimate`'s for the same recording. Only the
    channels the estimate uses are read (:func:`estimate_channels`). A model
    whose methods read a channel outside the recording contract that the file
    has (a second sensor's, such as ``acc_radial_shoulder_left``), which the
    streaming estimator does not carry, is run on the whole recording instead
    (:func:`estimate`): the same table, with memory that grows with it.

    Parameters
    ----------
    sink : callable, optional
        ``sink(rows)`` takes each block's rows of the table (a DataFrame), in
        order, for a table that is never whole in memory
        (:class:`smarttire.io.tables.TableWriter.write`); the result's
        ``table`` then has no rows, and its ``table_summary`` counts them.
    progress : callable, optional
        ``progress(iterable, total)`` wrapping the loop over blocks, for a
        format that says how many samples it holds without reading them
        (Parquet, MDF 4).
    column_sink : callable, optional
        As ``sink``, with each block's rows as :data:`Columns` instead of a
        DataFrame (what ``smarttire estimate`` writes with
        :class:`~smarttire.io.tables.TableWriter`): pandas is then not
        imported at all. Give one of ``sink`` and ``column_sink``.
    pressure : float, optional
        A constant inflation pressure [kPa] for a recording without one
        (:func:`with_pressure`).

    Other parameters are :func:`estimate_chunked`'s.
    """
    override = _check_method(model, method)
    streamed = model if override is None else replace(
        model, chosen={**model.chosen, **override})
    needed = estimate_channels(model, method)
    block = int(block_samples or CHUNK_SAMPLES)
    sizes: list[int] = []
    blocks = iter_blocks(path, block, channels, columns=needed, sizes=sizes)
    if sink is not None and column_sink is not None:
        raise ValueError("give sink or column_sink, not both")
    columns = [*ESTIMATE_COLUMNS, *EXTRA_COLUMNS]
    kept: list[Columns] = []
    summary = TableSummary()

    def give(part: Columns) -> None:
        if column_sink is not None:
            column_sink(part)
        elif sink is not None:
            sink(_frame(part))

    def take(rows: list[dict[str, object]]) -> None:
        if not rows:
            return
        part = columns_of(rows, columns)
        summary.add(part)
        if sink is None and column_sink is None:
            kept.append(part)
        else:
            give(part)

    first = next(blocks, None)  # opens the file: its size is known from here on
    if first is None:  # pragma: no cover - iter_blocks yields at least one block or raises
        raise MissingInputError("the file holds no samples", str(path))
    if any(name not in CHANNEL_UNITS for name in first.channel_names):
        blocks.close()  # a channel the stream does not carry: the whole recording
        return _estimate_whole(path, model, channels, method, needed, sink, column_sink,
                               pressure)
    first, pressure_notes = with_pressure(first, pressure)
    if not first.has("pressure"):
        raise MissingInputError(NO_PRESSURE, str(path))
    lateral = first.acc_lateral is not None
    has_camber = first.has("camber")
    told = notices(first.history) + pressure_notes  # what the reader assumed (a rate, say)
    stream = StreamingEstimator(streamed, first.sample_rate, first.metadata, lateral)
    sample_rate, metadata = first.sample_rate, first.metadata
    every: Iterable[Recording] = itertools.chain([first], blocks)
    del first
    if progress is not None and sizes:  # a bar when the format says how long the file is
        every = progress(every, -(-sizes[0] // block))
    peak = 0.0
    radial_sum, radial_n = 0.0, 0  # the radial mean, for a file without revolutions
    for rec in every:
        peak = max(peak, _acc_peak(rec))
        if rec.acc_radial is not None and summary.n_revolutions == 0:  # needed only then
            radial_sum += float(np.nansum(rec.acc_radial))
            radial_n += int(np.count_nonzero(np.isfinite(rec.acc_radial)))
        take(stream.push(rec))
    take(stream.flush())
    if summary.n_revolutions == 0:
        give(_empty_columns(columns))  # no revolution: the table's columns all the same
    runner: ModelRunner = stream._estimator  # the stream's runner: its counts and trackers
    warnings = told + runner.warnings(lateral) + stream.input_warnings()
    if summary.n_revolutions == 0:
        warnings.insert(0, NO_REVOLUTION + radial_sign_note(
            radial_sum / radial_n if radial_n else math.nan))
    warnings += world_lines(sample_rate, metadata, model, summary.ranges,
                            has_camber=has_camber)
    flag_note = flag_line(summary.flag_counts, summary.n_revolutions, metadata,
                          lambda: peak if peak > 0 else np.nan, model)
    if flag_note is not None:
        warnings.append(flag_note)
    if method is not None:
        warnings.append(f"the {model.methods[method].quantity} column is from method {method}")
    warnings += _outlier_warning(runner)
    table = _joined(kept) if kept else _empty_columns(columns)
    return EstimateResult(table, warnings, table_summary=summary)


def _empty_columns(names: Sequence[str]) -> dict[str, Any]:
    """:data:`Columns` of no revolution (numbers float64, ``flags`` str)."""
    return {name: [] if name == "flags" else np.empty(0) for name in names}


def _joined(parts: Sequence[Columns]) -> Columns:
    """Blocks of :data:`Columns`, one after the other."""
    if len(parts) == 1:
        return parts[0]
    return {name: ([v for part in parts for v in part[name]] if name == "flags"
                   else np.concatenate([part[name] for part in parts]))
            for name in parts[0]}


def _frame(columns: Columns) -> pd.DataFrame:
    """:data:`Columns` as a DataFrame."""
    import pandas as pd

    return pd.DataFrame(dict(columns))


def _estimate_whole(path: str | os.PathLike[str], model: CalibratedModel, channels: Any,
                    method: str | None, needed: Sequence[str],
                    sink: Callable[[pd.DataFrame], None] | None,
                    column_sink: Callable[[Columns], None] | None = None,
                    pressure: float | None = None) -> EstimateResult:
    """:func:`estimate_chunked_result` for a model whose methods read a channel the
    stream does not carry (a second sensor's, outside the contract): the recording
    read whole and :func:`estimate` run on it."""
    try:
        recording, notes = with_pressure(read(path, channels, columns=needed), pressure)
        result = estimate(recording, model, method)
        result.warnings[:0] = notes
    except DataError as exc:
        raise exc.with_source(str(path)) from None
    if sink is not None or column_sink is not None:
        table = result.table
        if column_sink is not None:
            column_sink({str(name): table[name].to_numpy() for name in table.columns})
        else:
            assert sink is not None
            sink(table)
        result = EstimateResult(table.iloc[:0], result.warnings, result.data,
                                TableSummary.of(table))
    return result


# -- evaluation -------------------------------------------------------------------


def load_error_summary(
    estimate_n: np.ndarray, truth_n: np.ndarray, tolerance: float = CONVERGENCE_TOLERANCE
) -> dict[str, float]:
    """Load error in the paper's terms.

    Parameters
    ----------
    estimate_n, truth_n : ndarray
        Estimated and true load per revolution [N].
    tolerance : float
        Relative error band of the convergence criterion.

    Returns
    -------
    dict
        ``error_after_warmup`` [%]: mean absolute error over every revolution
        after the first :data:`~smarttire.estimators.selection.WARMUP`;
        ``convergence``: the first revolution after which the error stays
        within ``tolerance`` until the first manoeuvre (or the end), in
        revolutions from the start; ``recovery``: the longest such time after
        a manoeuvre. A manoeuvre is the true load leaving the band of
        ``tolerance`` about its value at the last one (or the start): a step,
        or a ramp such as a braking, however fast. ``error_mean`` and ``error_max`` [%]: mean
        and largest absolute error over the revolutions after convergence,
        transients after steps included; ``error_steady`` [%]: the mean
        without those transients.
    """
    est = np.asarray(estimate_n, dtype=np.float64)
    true = np.asarray(truth_n, dtype=np.float64)
    ok = np.isfinite(est) & np.isfinite(true) & (true > 0)
    nan = float("nan")
    if ok.sum() == 0:
        return {"error_after_warmup": nan, "convergence": nan, "recovery": nan,
                "error_mean": nan, "error_max": nan, "error_steady": nan, "n": 0}
    rel = np.full(est.size, np.inf)
    rel[ok] = np.abs(est[ok] - true[ok]) / true[ok]
    # Manoeuvres: the truth leaving the band about its value at the last one.
    steps: list[int] = []
    level = math.nan
    for k, value in enumerate(true.tolist()):
        if not (math.isfinite(value) and value > 0):
            continue
        if not math.isfinite(level):
            level = value
        elif abs(value - level) > tolerance * level:
            steps.append(k)
            level = value
    bounds = [0, *steps, est.size]

    def settle(lo: int, hi: int) -> int:
        """Revolutions from ``lo`` until the error stays in the band up to ``hi``."""
        inside = rel[lo:hi] <= tolerance
        if inside.size == 0:
            return 0
        if not inside[-1]:
            return hi - lo
        outside = np.flatnonzero(~inside)
        return int(outside[-1] + 1) if outside.size else 0

    times = [settle(bounds[i], bounds[i + 1]) for i in range(len(bounds) - 1)]
    convergence = times[0]
    transient = np.zeros(est.size, dtype=bool)
    for i, t in enumerate(times):
        transient[bounds[i] : bounds[i] + t] = True
    after = np.arange(est.size) >= convergence
    sel = after & ok
    steady = sel & ~transient
    pct = 100.0 * np.where(np.isfinite(rel), rel, np.nan)
    warm = ok & (np.arange(est.size) >= WARMUP)
    return {
        "error_after_warmup": float(np.nanmean(pct[warm])) if warm.any() else nan,
        "convergence": float(convergence),
        "recovery": float(max(times[1:])) if len(times) > 1 else 0.0,
        "error_mean": float(np.nanmean(pct[sel])) if sel.any() else nan,
        "error_max": float(np.nanmax(pct[sel])) if sel.any() else nan,
        "error_steady": float(np.nanmean(pct[steady])) if steady.any() else nan,
        "n": int(ok.sum()),
    }


def coverage(estimate_n: np.ndarray, std_n: np.ndarray, truth_n: np.ndarray,
             warmup: int = WARMUP) -> dict[str, float]:
    """Share of revolutions (after ``warmup``) whose truth lies within 1σ and 2σ.

    A calibrated σ has about 68 % and 95 %.
    """
    est, std, true = (np.asarray(a, dtype=np.float64) for a in (estimate_n, std_n, truth_n))
    ok = np.isfinite(est) & np.isfinite(std) & np.isfinite(true)
    ok &= np.arange(est.size) >= warmup
    if not ok.any():
        return {"coverage_1sigma": float("nan"), "coverage_2sigma": float("nan")}
    z = np.abs(est[ok] - true[ok]) / np.maximum(std[ok], 1e-12)
    return {"coverage_1sigma": float(np.mean(z <= 1.0)),
            "coverage_2sigma": float(np.mean(z <= 2.0))}


@dataclass
class Evaluation:
    """Errors of an estimate against the recording's labels."""

    summary: dict[str, dict[str, float]]
    table: pd.DataFrame
    warnings: list[str] = field(default_factory=list)

    def rows(self) -> list[tuple[str, str, str, float]]:
        """(quantity, metric, unit, value) rows for printing."""
        units = {"convergence": "rev", "recovery": "rev", "n": "rev",
                 "coverage_1sigma": "-", "coverage_2sigma": "-"}
        out = []
        for quantity, metrics in self.summary.items():
            for metric, value in metrics.items():
                unit = units.get(metric, "%" if quantity.startswith("load") else
                                 ("deg" if quantity == "slip_angle" else
                                  ("mm" if quantity == "tread_depth" else "m/s")))
                out.append((quantity, metric, unit, value))
        return out


def evaluate(recording: Recording, model: CalibratedModel,
             method: str | None = None) -> Evaluation:
    """Estimate ``recording`` and set the result against its labels.

    Quantities without a label in the recording are left out of the summary;
    ``method`` as in :func:`estimate`.

    Examples
    --------
    >>> from smarttire import sample_data
    >>> ev = evaluate(sample_data.drive(), sample_data.model())
    >>> sorted(ev.summary)[:3]
    ['load', 'load_contact_length', 'load_revolution']
    >>> bool(ev.summary["load"]["error_mean"] < 5.0)   # mean |error| [%] against the labels
    True
    """
    result = estimate(recording, model, method)
    table = result.table
    feats_truth = result.features
    summary: dict[str, dict[str, float]] = {}
    warnings = list(result.warnings)
    if "load" in feats_truth:
        true_load = feats_truth["load"].to_numpy(dtype=np.float64)
        table["true_load"] = true_load
        summary["load"] = {**load_error_summary(table["load"].to_numpy(), true_load),
                           **coverage(table["load"].to_numpy(), table["load_std"].to_numpy(),
                                      true_load)}
        summary["load_contact_length"] = load_error_summary(
            table["load_contact_length"].to_numpy(), true_load
        )
        if "load_dynamic" in feats_truth:
            true_dynamic = feats_truth["load_dynamic"].to_numpy(dtype=np.float64)
            table["true_load_dynamic"] = true_dynamic
            summary["load_revolution"] = load_error_summary(
                table["load_revolution"].to_numpy(), true_dynamic)
    else:
        warnings.append("no load label: load errors are not computed")
    if "slip_angle" in feats_truth:
        truth = feats_truth["slip_angle"].to_numpy(dtype=np.float64)
        table["true_slip_angle"] = truth
        err = table["slip_angle"].to_numpy() - truth
        ok = np.isfinite(err)
        summary["slip_angle"] = {
            "error_rms": float(np.sqrt(np.mean(err[ok] ** 2))) if ok.any() else np.nan,
            "error_max": float(np.max(np.abs(err[ok]))) if ok.any() else np.nan,
            "error_mean": float(np.mean(err[ok])) if ok.any() else np.nan,
            "n": int(ok.sum()),
        }
    if "tread_depth" in feats_truth:
        truth = feats_truth["tread_depth"].to_numpy(dtype=np.float64)
        table["true_tread_depth"] = truth
        err = table["tread_depth"].to_numpy() - truth
        ok = np.isfinite(err)
        half = np.arange(err.size) >= err.size // 2  # after the tracker settled
        sel = ok & half
        summary["tread_depth"] = {
            "error_mean": float(np.mean(err[sel])) if sel.any() else np.nan,
            "error_rms": float(np.sqrt(np.mean(err[sel] ** 2))) if sel.any() else np.nan,
            "n": int(sel.sum()),
        }
    if "speed" in recording and model.rolling_circumference:
        err = table["speed_from_period"].to_numpy() - table["speed"].to_numpy()
        ok = np.isfinite(err)
        summary["speed_from_period"] = {
            "error_rms": float(np.sqrt(np.mean(err[ok] ** 2))) if ok.any() else np.nan,
            "error_max": float(np.max(np.abs(err[ok]))) if ok.any() else np.nan,
            "n": int(ok.sum()),
        }
    return Evaluation(summary, table, warnings)
