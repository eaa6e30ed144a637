"""Adaptive Kalman tracker of one quantity over revolutions (load, tread depth, slip angle).

Each revolution an estimator gives a noisy measurement ``z`` of a quantity that
moves slowly (a tyre load in N, a tread depth in mm, a slip angle in deg).
:class:`KalmanTracker` filters it revolution by revolution:

* **Model** [1]_. The state is the value alone (a random walk,
  ``x_k = x_{k-1} + w``, ``var w = q·dt``) or, with ``rate=True``, the value and
  its rate of change (constant velocity driven by a white-noise rate [5]_; the
  per-revolution covariance of the noise is ``q·[[dt³/3, dt²/2], [dt²/2, dt]]``).
  ``q`` is a spectral density, so the behaviour does not depend on the speed:
  ``dt`` is the revolution period. The measurement is ``z = x + v``,
  ``var v = R``.
* **Measurement noise learned online** [2]_. ``R`` (or, with a per-revolution
  variance ``r`` from the estimator, the factor ``λ`` in ``R = λ·r``) has an
  inverse-gamma posterior ``IG(α, β)`` that forgets with ``ρ`` as in Särkkä &
  Nummenmaa's variational-Bayes adaptive Kalman filter: before each update
  ``α ← ρα, β ← ρβ``; the estimate is ``R = β/α``; the prior is ``α₀ =
  noise_weight/2, β₀ = α₀·R₀``. When ``P⁻ ≪ R`` the update is theirs, ``α + 1/2,
  β + ν²/(2r)``. Their mean-field update weighs each innovation by the posterior
  residual ``z - x̂``, though, which vanishes when the filter believes ``R ≪
  P⁻``: an ``R`` that starts or drifts too small then hardly ever recovers
  (seen in simulation whenever ``q·dt`` is comparable to ``R``). Here the
  update is instead the inverse-gamma with the mode and curvature (in
  ``log λ``) of the exact posterior ``IG(λ; α, β)·N(ν; 0, S(λ))``, where
  ``S(λ) = P⁻(λ) + λr`` includes how ``P⁻`` itself depends on ``λ`` (its
  derivative is propagated with the covariance, as in recursive
  prediction-error methods [6]_). This is a recursive maximum-likelihood
  estimate that corrects itself from either side.
  Without a prior, the first :data:`WARMUP_MEASUREMENTS` valid measurements
  set ``R₀``: the sample variance about their mean (their line, with a rate)
  after leaving out gross outliers, less the spread of the random walk
  (without a rate); they
  are then filtered again from the first one on, so the state converges
  from the first revolution. Until then the results are provisional.
* **Outliers.** A measurement whose normalised innovation squared
  ``ν²/S`` (``ν = z - x̂⁻``, ``S = P⁻ + R``) exceeds ``gate²`` is refused
  (χ² test with one degree of freedom): the state stays as predicted and ``R``
  is not updated, unless refusals are sustained (more than :data:`_SUSTAINED`
  of a short record, memory about five measurements): then ``R`` was too
  small for these data (a rig's noise prior on a rough road) and each refused
  measurement counts as a censored one at the gate, so ``R`` grows until the
  measurements pass. An isolated outlier never changes ``R``.
* **Steps** [3]_. A two-sided CUSUM of ``ν/√S`` (drift ``k``, threshold ``h``)
  finds a step smaller than the gate: the measurement is taken and the value's
  variance grows by the squared shift the measurements since the statistic
  last left zero point to (at least by ``R``), so the next few measurements
  dominate. :data:`GATED_RUN` consecutive refused measurements on one side
  that agree with one another find a step larger than the gate: the value
  restarts from their mean (moved on to now by the rate, if any) with its
  variance ``R/n``. Either sets ``step`` on that revolution and clears the
  CUSUM; a refused measurement never moves the state.
* **Bounds** [4]_. After every update the mean is projected into ``[lower,
  upper]`` in the metric of ``P⁻¹``: the value is clipped and the rate, if any,
  moves with it through their covariance; ``P`` is kept. (Truncating the
  density instead, and filtering on with the truncated moments, pushes the
  estimate of a quantity that sits on its bound, a new tyre's tread depth,
  several σ inside it: each revolution's truncation adds to the last.)

The loop is written out in plain floats: it runs once per revolution, at tens
of thousands of revolutions per second, where numpy's per-call overhead would
cost more than the arithmetic. :meth:`KalmanTracker.run` is the array wrapper.

The reported ``std`` is ``√P`` of the value; with the right ``q`` it is
calibrated (the truth lies within ±1σ in 68 % of revolutions and within ±2σ
in 95 %), which the tests check on random walks with an unknown noise level.
When ``q·dt`` is much larger than ``R`` the data say little about ``R``, and
a ``measurement_noise`` prior from calibration helps.

References
----------
.. [1] R. E. Kalman, "A new approach to linear filtering and prediction
   problems", *Trans. ASME, J. Basic Engineering* 82(1):35–45, 1960,
   doi:10.1115/1.3662552.
.. [2] S. Särkkä, A. Nummenmaa, "Recursive noise adaptive Kalman filtering by
   variational Bayesian approximations", *IEEE Trans. Automatic Control*
   54(3):596–600, 2009, doi:10.1109/TAC.2008.2008348.
.. [3] E. S. Page, "Continuous inspection schemes", *Biometrika*
   41(1/2):100–115, 1954, doi:10.1093/biomet/41.1-2.100.
.. [4] D. Simon, "Kalman filtering with state constraints: a survey of linear
   and nonlinear algorithms", *IET Control Theory & Applications*
   4(8):1303–1318, 2010 (estimate projection; density truncation).
.. [5] Y. Bar-Shalom, X. R. Li, T. Kirubarajan, *Estimation with Applications
   to Tracking and Navigation*, Wiley, 2001 (continuous white-noise
   acceleration model; two-point initialisation of a constant-velocity state).
.. [6] L. Ljung, T. Söderström, *Theory and Practice of Recursive
   Identification*, MIT Press, 1983 (recursive prediction-error methods: the
   gradient of the innovation variance propagated with the filter).

Examples
--------
Noisy loads around 5 kN with one 10× outlier, which is refused:

>>> import numpy as np
>>> rng = np.random.default_rng(0)
>>> z = 5000.0 + 100.0 * rng.standard_normal(200)
>>> z[150] = 50_000.0
>>> tracker = KalmanTracker(TrackerSettings(process_noise=100.0))
>>> out = tracker.run(z, dt=0.1)
>>> bool(out.gated[150]), bool(out.value[150] == out.value[149])
(True, True)
>>> bool(abs(out.value[-1] - 5000.0) < 3 * out.std[-1])
True
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, fields
from itertools import chain
from typing import Any

import numpy as np

from smarttire.ranges import TRACKER_LIMITS

__all__ = [
    "GATED_RUN",
    "WARMUP_MEASUREMENTS",
    "KalmanTracker",
    "TrackerBase",
    "TrackerRun",
    "TrackerSettings",
    "TrackerStep",
]

#: Valid measurements that set the noise level when no prior is given.
WARMUP_MEASUREMENTS = 10
#: Consecutive refused measurements on one side that count as a step (two: a
#: revolution with a sensor fault never reaches the tracker, so two agreeing
#: refusals in a row are a real change, followed after two revolutions).
GATED_RUN = 2

_INF = math.inf
_NAN = math.nan
#: Smallest variance used [unit²]: keeps ``S`` positive on constant data.
_TINY = 1e-300
#: Largest variance used [unit²]: keeps every product finite.
_HUGE = 1e300
_MAX_FLOAT = sys.float_info.max
#: α of the noise posterior set by the warm-up (worth four measurements, of the ten).
_WARMUP_ALPHA = 2.0
#: Smallest α kept: the noise estimate is always worth at least one measurement.
_ALPHA_MIN = 0.5
#: Newton iterations of the noise update, and their tolerance [in log λ].
_VB_ITERATIONS = 50
_VB_TOLERANCE = 1e-10
#: Forgetting of the short record of refusals (memory about 5 measurements), and the
#: share of refusals in it above which they count as sustained (R too small).
_RECENT = 0.8
_SUSTAINED = 0.3
#: Forgetting of the innovation statistics (memory about 100 measurements).
_STAT_FORGETTING = 0.99
#: Warm-up measurements further than this many σ of the others from their fit are left out.
_SCREEN = 6.0

# Phases of the state.
_EMPTY = 0  # no state yet: the next valid measurement initialises it
_PRIOR_VALUE = 1  # rate model with a prior on the value only (initial_std)
_RATE_PENDING = 2  # rate model: the value is known, the next measurement gives the rate
_TRACKING = 3

#: One revolution's result as a tuple: value, std, measurement_std, innovation, gated, step.
_Row = tuple[float, float, float, float, bool, bool]

#: A run of measurements: total weight, weighted mean [unit], weighted mean time [s].
_EMPTY_RUN = (0.0, 0.0, 0.0)

_SETTINGS_BOUNDS = {"lower": -_INF, "upper": _INF, "gate": _INF, "step_threshold": _INF}


@dataclass(frozen=True)
class TrackerSettings:
    """Settings of a :class:`KalmanTracker` (JSON-ready through :meth:`to_dict`).

    Attributes
    ----------
    process_noise : float
        ``q``, spectral density of the state's random walk [unit²/s]; one
        revolution adds ``Q = q·dt`` to the variance of the value. With
        ``rate=True`` it drives the rate instead [unit²/s³].
    rate : bool
        Track ``[value, rate]`` (constant velocity) instead of the value alone:
        no steady lag behind a ramp, at the price of a noisier estimate.
    measurement_noise : float or None
        Prior ``R₀`` of one revolution's measurement variance [unit²], from
        calibration residuals say. None: learned from the first
        :data:`WARMUP_MEASUREMENTS` valid measurements. Not used when the
        measurements come with their own variance (``r`` of
        :meth:`KalmanTracker.update`): then the prior is that the given
        variance is right (factor 1).
    noise_weight : float
        How many revolutions the prior ``R₀`` is worth (``α₀ = noise_weight/2``).
    noise_forgetting : float
        ``ρ`` in (0, 1] of the noise estimate: its memory is about
        ``1/(1 - ρ)`` accepted measurements; 1 never forgets.
    gate : float
        Innovation gate [σ]: a measurement with ``ν²/S > gate²`` is refused.
    step_threshold : float
        CUSUM threshold ``h`` on the normalised innovations [σ].
    step_drift : float
        CUSUM drift ``k`` [σ per revolution]: smaller than half the step to be
        found quickly, large enough that noise does not add up.
    lower, upper : float
        Hard bounds of the value [unit] (tread depth: 0 and the new depth).
    initial_std : float or None
        σ of the state before the first measurement [unit]; needs an
        ``initial_value``. None: the first valid measurement initialises the
        state (no lag from a guessed start).
    process_noises : tuple of float
        Given (two or more), the quantity is tracked by a bank of random walks
        with these spectral densities [unit²/s] whose mixture the data choose
        (:class:`~smarttire.estimators.multiple_model.MultipleModelTracker`);
        ``process_noise`` and ``rate`` are then not used. Empty: one model.
    switch_rate : float
        How often the multiple models' modes switch [1/s]: the expected time
        in one bandwidth is about ``1/switch_rate``; 0.2 is a change of
        driving state every five seconds or so. The load error hardly depends
        on it (0.1 to 1 per second moved the median world's error by less
        than 0.1 percentage points, ``benchmarks/worlds.py``).

    Examples
    --------
    >>> s = TrackerSettings(process_noise=0.5, lower=0.0)
    >>> TrackerSettings.from_dict(s.to_dict()) == s
    True
    >>> s.to_dict()["upper"] is None
    True
    """

    process_noise: float
    rate: bool = False
    measurement_noise: float | None = None
    noise_weight: float = 20.0
    noise_forgetting: float = 0.99
    gate: float = 4.0
    step_threshold: float = 5.0
    step_drift: float = 0.5
    lower: float = -_INF
    upper: float = _INF
    initial_std: float | None = None
    process_noises: tuple[float, ...] = ()
    switch_rate: float = 0.2

    def __post_init__(self) -> None:
        def number(name: str, value: Any) -> float:
            if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
                raise ValueError(f"{name} must be a number, not {value!r}")
            value = float(value)
            if math.isnan(value):
                raise ValueError(f"{name} must be a number, not NaN")
            if name in TRACKER_LIMITS:  # the range, as the model file's schema has it
                TRACKER_LIMITS[name].check(name, value)
            object.__setattr__(self, name, value)
            return value

        number("process_noise", self.process_noise)
        if not isinstance(self.rate, (bool, np.bool_)):
            raise ValueError(f"rate must be True or False, not {self.rate!r}")
        object.__setattr__(self, "rate", bool(self.rate))
        if self.measurement_noise is not None:
            number("measurement_noise", self.measurement_noise)
        for name in ("noise_weight", "noise_forgetting", "gate", "step_threshold",
                     "step_drift"):
            number(name, getattr(self, name))
        lower = number("lower", self.lower)
        upper = number("upper", self.upper)
        if lower > upper or lower == _INF or upper == -_INF:
            raise ValueError(f"lower must not exceed upper, not lower={lower} > upper={upper}")
        if self.initial_std is not None:
            number("initial_std", self.initial_std)

        if isinstance(self.process_noises, (str, bytes)) or not isinstance(
                self.process_noises, (list, tuple)):
            raise ValueError(
                f"process_noises must be a list of numbers, not {self.process_noises!r}")
        if any(isinstance(v, bool) or not isinstance(v, (int, float, np.number))
               for v in self.process_noises):
            raise ValueError(f"process_noises must be numbers, not {list(self.process_noises)!r}")
        qs = tuple(float(v) for v in self.process_noises)
        if len(qs) == 1 or len(qs) > 16 or not all(0.0 < v < _INF for v in qs):
            raise ValueError("process_noises must be empty or 2 to 16 finite numbers > 0 "
                             f"[unit²/s], not {list(qs)}")
        object.__setattr__(self, "process_noises", qs)
        number("switch_rate", self.switch_rate)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict; infinite bounds, gate and threshold become None."""
        out = asdict(self)
        out["process_noises"] = list(self.process_noises)
        for name in _SETTINGS_BOUNDS:
            if math.isinf(out[name]):
                out[name] = None
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> TrackerSettings:
        """From :meth:`to_dict`'s output; unknown keys raise ``ValueError``.

        None for ``lower``, ``upper``, ``gate`` or ``step_threshold`` means
        the infinite value (no bound, no gate, no CUSUM).
        """
        if not isinstance(data, Mapping):
            raise ValueError(f"tracker settings must be a mapping, not {type(data).__name__}")
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ValueError(
                f"unknown tracker settings: {', '.join(sorted(map(str, unknown)))}"
                f" (known: {', '.join(sorted(known))})"
            )
        if "process_noise" not in data:
            raise ValueError("tracker settings need process_noise")
        values = dict(data)
        for name, infinite in _SETTINGS_BOUNDS.items():
            if name in values and values[name] is None:
                values[name] = infinite
        return cls(**values)


@dataclass(frozen=True, slots=True)
class TrackerStep:
    """One revolution's result of :meth:`KalmanTracker.update`.

    Attributes
    ----------
    value : float
        Posterior mean of the value [unit] (the predicted one when the
        measurement was refused or invalid; NaN before any information).
    std : float
        Its posterior standard deviation ``√P`` [unit] (NaN while unknown).
    measurement_std : float
        ``√R`` of this revolution's measurement [unit] (NaN while unknown).
    innovation : float
        ``z - x̂⁻`` [unit] (NaN when there was no prediction or measurement).
    gated : bool
        The measurement was refused.
    step : bool
        A step was found on this revolution and the gain opened.
    """

    value: float
    std: float
    measurement_std: float
    innovation: float
    gated: bool
    step: bool


@dataclass
class TrackerRun:
    """:meth:`KalmanTracker.run`'s result: :class:`TrackerStep`'s fields as arrays."""

    value: np.ndarray
    std: np.ndarray
    measurement_std: np.ndarray
    innovation: np.ndarray
    gated: np.ndarray
    step: np.ndarray

    def __len__(self) -> int:
        return int(self.value.shape[0])


def _noise_update(
    alpha: float, lam: float, nu2: float, p: float, r: float
) -> tuple[float, float]:
    """Inverse-gamma posterior of the noise factor ``λ`` after one innovation.

    The exact posterior ``IG(λ; α, β)·N(ν; 0, p + λr)`` is replaced by the
    inverse-gamma with the same mode and curvature in ``log λ`` (Laplace);
    ``p + λr`` is the innovation variance as a function of ``λ`` (linearised
    about the current ``λ``). With ``p = 0`` this is the conjugate update
    ``α + 1/2, β + ν²/(2r)`` of Särkkä & Nummenmaa (2009); with ``p > 0`` it is
    its exact-likelihood counterpart (their mean-field update weighs the
    innovation by the posterior residual, which vanishes when ``λr ≪ p`` and
    lets ``λ`` collapse).

    Parameters
    ----------
    alpha : float
        Prior (already forgotten) shape ``α``.
    lam : float
        Prior estimate ``λ = β/α`` [unit² without a hint, else 1].
    nu2 : float
        Innovation squared ``ν²`` [unit²].
    p : float
        Part of the innovation variance that does not grow with ``λ`` [unit²].
    r : float
        Growth of the innovation variance with ``λ`` (the hint, or 1, plus the
        slope of ``P⁻``).

    Returns
    -------
    alpha, lam : float
        Posterior shape and estimate ``β/α`` (the mode in ``log λ``).

    Examples
    --------
    >>> alpha, lam = _noise_update(10.0, 2.0, 9.0, 0.0, 1.0)  # β: 20 + 9/2
    >>> alpha, round(alpha * lam, 12)
    (10.5, 24.5)
    """
    lam0 = lam
    if not (0.0 <= p < _INF and 0.0 < r < _INF):
        return alpha, lam0
    # Written with local names and comparisons for min/max (the builtins'
    # choice of argument, NaN included): it runs once per revolution, with a
    # few Newton steps each.
    exp, tiny, huge, tolerance = math.exp, _TINY, _HUGE, _VB_TOLERANCE
    neg_alpha, neg_tolerance = -alpha, -_VB_TOLERANCE
    for _ in range(_VB_ITERATIONS):
        rl = r * lam
        big_s = p + rl
        if tiny > big_s:
            big_s = tiny
        w = rl / big_s  # share of the innovation variance due to the noise
        if 1.0 < w:
            w = 1.0
        t = nu2 / big_s
        ratio = lam0 / lam  # β/(αλ)
        half_w = 0.5 * w
        f1 = alpha * (ratio - 1.0) + half_w * (t - 1.0)
        f2 = neg_alpha * ratio + half_w * ((1.0 - 2.0 * w) * t - (1.0 - w))
        dy = -f1 / f2 if f2 < 0.0 else math.copysign(1.0, f1)
        if not dy == dy:
            return alpha, lam0
        if -2.0 > dy:
            dy = -2.0
        if 2.0 < dy:
            dy = 2.0
        lam *= exp(dy)
        if tiny > lam:
            lam = tiny
        if huge < lam:
            lam = huge
        if dy <= tolerance and dy >= neg_tolerance:  # abs(dy) <= tolerance: dy is a number
            break
    rl = r * lam
    big_s = p + rl
    if tiny > big_s:
        big_s = tiny
    w = rl / big_s
    if 1.0 < w:
        w = 1.0
    t = nu2 / big_s
    # Curvature at the mode: α + w(1 - w/2) - w(1 - w)t, at most α + 1/2.
    alpha_new = alpha + w * (1.0 - 0.5 * w) - w * (1.0 - w) * t
    if alpha > alpha_new:  # max(alpha_new, alpha, _ALPHA_MIN)
        alpha_new = alpha
    if _ALPHA_MIN > alpha_new:
        alpha_new = _ALPHA_MIN
    if not alpha_new < _INF:  # not a number
        return alpha, lam0
    return alpha_new, lam


def _run_add(
    run: tuple[float, float, float], z: float, weight: float, time: float
) -> tuple[float, float, float]:
    """``run`` with one more measurement ``z`` of weight ``weight`` taken at ``time``."""
    total, mean, mean_time = run
    total += weight
    f = weight / total
    mean += f * (z - mean)  # _finite, written out
    if -_MAX_FLOAT > mean:
        mean = -_MAX_FLOAT
    return total, _MAX_FLOAT if _MAX_FLOAT < mean else mean, mean_time + f * (time - mean_time)


def _as_run(values: tuple[float, ...]) -> tuple[float, float, float]:
    return values[0], values[1], values[2]


def _weighted_fit(
    ts: list[float], zs: list[float], ws: list[float], line: bool
) -> Callable[[float], float]:
    """Weighted least-squares level (or line, ``line=True``) through ``(t, z)``."""
    total = sum(ws)
    t_mean = sum(w * t for w, t in zip(ws, ts, strict=True)) / total
    z_mean = sum(w * z for w, z in zip(ws, zs, strict=True)) / total
    slope = 0.0
    if line:
        stt = sum(w * _square(t - t_mean) for w, t in zip(ws, ts, strict=True))
        stz = sum(w * (t - t_mean) * (z - z_mean) for w, t, z in zip(ws, ts, zs, strict=True))
        slope = stz / stt if stt > 0.0 else 0.0
    return lambda t: z_mean + slope * (t - t_mean)


def _residual_variance(
    kept: list[int], ts: list[float], zs: list[float], ws: list[float],
    fit: Callable[[float], float], n_params: int,
) -> float:
    """Weighted residual variance of the points ``kept`` about ``fit``."""
    dof = len(kept) - n_params
    if dof < 1:
        return _NAN
    return sum(ws[i] * _square(zs[i] - fit(ts[i])) for i in kept) / dof


def _finite(x: float) -> float:
    """``x`` with an overflow to ±inf brought back to the largest float."""
    return min(max(x, -_MAX_FLOAT), _MAX_FLOAT)


def _slope(x: float) -> float:
    """A derivative kept finite (0 where it is not a number)."""
    return _finite(x) if x == x else 0.0


def _square(x: float) -> float:
    """``x²``, inf where it overflows (``x ** 2`` would raise)."""
    return x * x


def _clip_variance(v: float) -> float:
    return min(max(v, _TINY), _HUGE)


_STATE_KEYS = (
    "phase", "mode", "m0", "m1", "p00", "p01", "p11", "d00", "d01", "d11", "alpha", "noise_factor",
    "clock", "cusum", "up_run", "down_run", "run_side", "run_n", "gated_run",
    "pending_dt", "last_r", "buffer", "warm_value", "warm_std",
    "n_updates", "n_gated", "n_steps", "nis_sum", "nis_weight", "gate_sum", "gate_weight",
    "gate_recent",
)  # fmt: skip


def _json_ready(x: Any) -> Any:
    """``x`` with every non-finite float (in lists, too) as None."""
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, (list, tuple)):
        return [_json_ready(v) for v in x]
    return x


class TrackerBase:
    """What every tracker shares: the refusal and innovation statistics, and
    :meth:`run` over arrays. A subclass gives ``_update(z, dt, r, valid)`` (one
    revolution's value, std, measurement std, innovation, gated, step) and keeps
    ``n_updates``, ``n_gated`` and the forgotten sums of refusals and of ``ν²/S``."""

    n_updates: int
    n_gated: int
    _gate_sum: float
    _gate_weight: float
    _nis_sum: float
    _nis_weight: float

    def _update(self, z: float, dt: float, r: float | None,
                valid: bool) -> tuple[float, float, float, float, bool, bool]:
        raise NotImplementedError

    def _state(self, keys: tuple[str, ...]) -> dict[str, Any]:
        """The attributes ``keys`` name (``n_…`` as named, the others with a
        leading underscore), JSON-ready: a non-finite float becomes None."""
        return {key: _json_ready(getattr(self, key if key.startswith("n_") else "_" + key))
                for key in keys}

    @property
    def gated_fraction(self) -> float:
        """Fraction of the valid measurements refused since the start (0 before any)."""
        n = self.n_updates + self.n_gated
        return self.n_gated / n if n else 0.0

    @property
    def recent_gated_fraction(self) -> float:
        """Fraction refused of about the last 100 valid measurements (NaN before any)."""
        return self._gate_sum / self._gate_weight if self._gate_weight else _NAN

    @property
    def nis_mean(self) -> float:
        """Mean ``ν²/S`` of about the last 100 accepted measurements (NaN before any).

        About 1 when the model fits; well above 1 means the innovations are
        larger than the filter expects (``q`` too small, or the noise changed
        faster than the noise estimate follows).
        """
        return self._nis_sum / self._nis_weight if self._nis_weight else _NAN

    def run(self, z: Any, dt: Any, r: Any = None, valid: Any = None) -> TrackerRun:
        """:meth:`update` over arrays (one element per revolution), continuing the state.

        Parameters
        ----------
        z : array_like
            Measurements [unit], shape (n,).
        dt : float or array_like
            Revolution periods [s], scalar or shape (n,).
        r : float, array_like or None
            Measurement variances [unit²] (see :meth:`update`); NaN entries
            make their revolutions invalid.
        valid : array_like of bool or None
            False for revolutions to predict over only (None: all valid).

        Returns
        -------
        TrackerRun
        """
        zs = np.asarray(z, dtype=np.float64)
        if zs.ndim != 1:
            raise ValueError(f"z must be one-dimensional, not of shape {zs.shape}")
        n = zs.shape[0]
        dts = np.broadcast_to(np.asarray(dt, dtype=np.float64), (n,))
        if n and not (np.all(dts > 0.0) and np.all(np.isfinite(dts))):
            raise ValueError("dt must be finite and > 0 [s] on every revolution")
        rs: list[Any] = [None] * n
        if r is not None:
            rs = np.broadcast_to(np.asarray(r, dtype=np.float64), (n,)).tolist()
        vs: list[Any] = [True] * n
        if valid is not None:
            vs = np.broadcast_to(np.asarray(valid, dtype=bool), (n,)).tolist()
        step = self._update
        rows = [step(zi, di, ri, vi) for zi, di, ri, vi in zip(zs.tolist(), dts.tolist(), rs,
                                                                 vs, strict=True)]
        # The rows' numbers in one pass (np.array on a list of tuples costs more).
        out = np.fromiter(chain.from_iterable(rows), dtype=np.float64,
                          count=6 * n).reshape(n, 6)
        return TrackerRun(
            value=out[:, 0],
            std=out[:, 1],
            measurement_std=out[:, 2],
            innovation=out[:, 3],
            gated=out[:, 4] != 0.0,
            step=out[:, 5] != 0.0,
        )


class KalmanTracker(TrackerBase):
    """Adaptive Kalman tracker of one quantity, one revolution at a time.

    See the module docstring for the model, the noise learning, the gate, the
    step detector and the bounds.

    Parameters
    ----------
    settings : TrackerSettings
    initial_value : float or None
        The value [unit] before the first measurement. With
        ``settings.initial_std`` it is a prior that the measurements update;
        without, it is only reported until the first valid measurement, which
        then initialises the state.

    Attributes
    ----------
    settings : TrackerSettings
    initial_value : float or None
    n_updates : int
        Measurements that moved the state (initialisation, accepted
        measurements, steps).
    n_gated : int
        Measurements refused by the gate.
    n_steps : int
        Steps found (the gain opened).

    Examples
    --------
    A step of 20 % in loads with 2 % noise is followed within a few
    revolutions; a single outlier is refused:

    >>> import numpy as np
    >>> rng = np.random.default_rng(1)
    >>> truth = np.where(np.arange(300) < 200, 5000.0, 6000.0)
    >>> z = truth + 100.0 * rng.standard_normal(300)
    >>> out = KalmanTracker(TrackerSettings(process_noise=1000.0)).run(z, dt=0.05)
    >>> first = int(np.argmax(out.step[200:]))  # revolutions after the step
    >>> first <= 4, bool(np.all(np.abs(out.value[205:] - 6000.0) < 300.0))
    (True, True)
    """

    def __init__(self, settings: TrackerSettings, initial_value: float | None = None) -> None:
        if not isinstance(settings, TrackerSettings):
            raise ValueError(f"settings must be TrackerSettings, not {type(settings).__name__}")
        if initial_value is not None:
            initial_value = float(initial_value)
            if not math.isfinite(initial_value):
                raise ValueError(f"initial_value must be finite, not {initial_value}")
            if not settings.lower <= initial_value <= settings.upper:
                raise ValueError(
                    f"initial_value {initial_value} lies outside the bounds "
                    f"[{settings.lower}, {settings.upper}]"
                )
        if settings.initial_std is not None and initial_value is None:
            raise ValueError("settings.initial_std needs an initial_value")
        self.settings = settings
        self.initial_value = initial_value
        s = settings
        self._q = s.process_noise
        self._rate = s.rate
        self._rho = s.noise_forgetting
        self._gate = s.gate
        self._gate2 = s.gate * s.gate
        self._h = s.step_threshold
        self._k = s.step_drift
        self._lo = s.lower
        self._hi = s.upper
        self._bounded = s.lower > -_INF or s.upper < _INF
        self.reset()

    # ------------------------------------------------------------------ state

    def reset(self) -> KalmanTracker:
        """Forget everything: back to the state before the first revolution."""
        s = self.settings
        self._phase = _EMPTY
        self._mode: str | None = None  # "plain" (R learned) or "hint" (R = λ·r)
        self._m0 = 0.0 if self.initial_value is None else self.initial_value
        self._m1 = 0.0
        self._p00 = 0.0
        self._p01 = 0.0
        self._p11 = 0.0
        # ∂P/∂λ: how the covariance would change with the noise factor (for its update).
        self._d00 = self._d01 = self._d11 = 0.0
        if s.initial_std is not None:
            self._p00 = s.initial_std * s.initial_std
            self._phase = _PRIOR_VALUE if self._rate else _TRACKING
        self._alpha: float | None = None
        self._noise_factor: float | None = None  # λ = β/α
        self._clock = 0.0  # time since the start [s]
        # CUSUM statistics up and down, and the measurements since each last left 0.
        self._cusum = (0.0, 0.0)
        self._up_run = self._down_run = _EMPTY_RUN
        # Consecutive refused measurements on one side.
        self._run_side = 0
        self._run_n = 0
        self._gated_run = _EMPTY_RUN
        self._pending_dt = 0.0
        self._last_r = 1.0
        self._buffer: list[tuple[float, float, float | None]] | None = None
        self._warm_value = _NAN
        self._warm_std = _NAN
        self._frozen_noise = False  # replaying the warm-up: its noise level is already set
        self.n_updates = 0
        self.n_gated = 0
        self.n_steps = 0
        self._nis_sum = 0.0
        self._nis_weight = 0.0
        self._gate_sum = 0.0
        self._gate_recent = 0.0
        self._gate_weight = 0.0
        return self

    def get_state(self) -> dict[str, Any]:
        """JSON-ready state (plain floats, ints, strings, lists and None; no NaN).

        :meth:`set_state` on a tracker with the same settings resumes exactly:
        the results are bit for bit those of an uninterrupted run.
        """
        state = self._state(_STATE_KEYS)
        state["rate"] = self._rate
        return state

    def set_state(self, state: Mapping[str, Any]) -> KalmanTracker:
        """Restore a state from :meth:`get_state` (of a tracker with the same settings)."""
        missing = [key for key in (*_STATE_KEYS, "rate") if key not in state]
        if missing:
            raise ValueError(f"tracker state lacks {', '.join(missing)}")
        if bool(state["rate"]) != self._rate:
            raise ValueError(f"tracker state is of a rate={bool(state['rate'])} tracker")

        def num(key: str, default: float = _NAN) -> float:
            value = state[key]
            return default if value is None else float(value)

        def opt(key: str) -> float | None:
            value = state[key]
            return None if value is None else float(value)

        self._phase = int(state["phase"])
        mode = state["mode"]
        if mode not in (None, "plain", "hint"):
            raise ValueError(f"unknown tracker noise mode {mode!r}")
        self._mode = mode
        def numbers(key: str, n: int) -> tuple[float, ...]:
            values = tuple(float(x) for x in state[key])
            if len(values) != n:
                raise ValueError(f"tracker state: {key} must hold {n} numbers")
            return values

        up, down = numbers("cusum", 2)
        self._cusum = (up, down)
        self._up_run, self._down_run, self._gated_run = (
            _as_run(numbers(key, 3)) for key in ("up_run", "down_run", "gated_run")
        )
        for key in ("clock", "m0", "m1", "p00", "p01", "p11", "d00", "d01", "d11",
                    "pending_dt", "last_r",
                    "nis_sum", "nis_weight", "gate_sum", "gate_weight", "gate_recent"):
            setattr(self, "_" + key, num(key))
        self._alpha = opt("alpha")
        self._noise_factor = opt("noise_factor")
        self._run_side = int(state["run_side"])
        self._run_n = int(state["run_n"])
        buffer = state["buffer"]
        self._buffer = None if buffer is None else [
            (float(z), float(dt), None if r is None else float(r)) for z, dt, r in buffer
        ]
        self._warm_value = num("warm_value")
        self._warm_std = num("warm_std")
        self.n_updates = int(state["n_updates"])
        self.n_gated = int(state["n_gated"])
        self.n_steps = int(state["n_steps"])
        return self

    # ------------------------------------------------------------- properties

    @property
    def value(self) -> float:
        """Current estimate of the value [unit] (NaN before any information)."""
        if self._buffer is not None:
            return self._warm_value
        if self._phase == _EMPTY:
            return _NAN if self.initial_value is None else self.initial_value
        return self._m0

    @property
    def std(self) -> float:
        """Current posterior σ of the value [unit] (NaN while unknown)."""
        if self._buffer is not None:
            return self._warm_std
        if self._phase == _EMPTY:
            return _NAN
        return math.sqrt(self._p00)

    @property
    def rate(self) -> float:
        """Current estimate of the rate [unit/s] (0 without ``rate=True``; NaN before two)."""
        if not self._rate:
            return 0.0
        return self._m1 if self._phase == _TRACKING else _NAN

    @property
    def measurement_std(self) -> float:
        """``√R`` of the latest measurement [unit] (NaN while the noise is unknown)."""
        if self._noise_factor is None:
            return _NAN
        return math.sqrt(_clip_variance(self._noise_factor * self._last_r))

    # ----------------------------------------------------------------- update

    def update(
        self, z: float, dt: float, r: float | None = None, valid: bool = True
    ) -> TrackerStep:
        """One revolution: predict over ``dt``, then take the measurement ``z``.

        Parameters
        ----------
        z : float
            This revolution's measurement [unit]; not finite: not a measurement.
        dt : float
            Time since the previous revolution [s] (the revolution period), > 0.
        r : float or None
            The measurement's own variance [unit²] from the estimator, if it has
            one. Given, ``R = λ·r`` with the factor ``λ`` learned online (about
            1 when ``r`` is right, the prior); None, ``R`` itself is learned.
            Give it on every revolution or on none. A given ``r`` that is not
            finite and > 0 makes the revolution invalid.
        valid : bool
            False for a revolution flagged for a sensor fault: predict only.

        Returns
        -------
        TrackerStep
        """
        return TrackerStep(*self._update(float(z), float(dt), r, bool(valid)))

    # --------------------------------------------------------------- internals

    def _update(
        self, z: float, dt: float, r: float | None, valid: bool
    ) -> _Row:
        if not 0.0 < dt < _INF:
            raise ValueError(f"dt must be finite and > 0 [s], not {dt}")
        clock = self._clock + dt  # _finite, written out
        if -_MAX_FLOAT > clock:
            clock = -_MAX_FLOAT
        self._clock = _MAX_FLOAT if _MAX_FLOAT < clock else clock
        ok = valid and -_INF < z < _INF
        rr = 1.0
        if ok:
            if r is None:
                if self._mode == "hint":
                    raise ValueError("r was given on earlier revolutions: give it on every one")
            else:
                r = float(r)
                if self._mode == "plain":
                    raise ValueError("r was not given on earlier revolutions: give it on none")
                if 0.0 < r < _INF:
                    rr = _TINY if _TINY > r else r
                    rr = _HUGE if _HUGE < rr else rr
                else:
                    ok = False
            if ok and self._alpha is None and self._buffer is None:
                self._start_noise(r)
        if self._buffer is not None:
            return self._warmup(z, dt, rr if r is not None else None, ok)
        if ok:
            self._last_r = rr
        phase = self._phase
        if phase != _TRACKING:
            if phase == _RATE_PENDING:
                self._pending_dt = _finite(self._pending_dt + dt)
                if ok:
                    return self._measure_rate(z, rr)
            elif ok:
                return self._first(z, rr)
            return self._output(_NAN, False, False)
        self._predict(dt)
        if not ok:
            return self._output(_NAN, False, False)
        # The measurement: gate, CUSUM (its runs through _run_add),
        # variational-Bayes noise update and Kalman update, the statistics, the
        # bound and the output, written out here (this runs once per
        # revolution) with the builtins' choice of min/max.
        alpha, lam = self._alpha, self._noise_factor
        assert alpha is not None and lam is not None
        big_r = lam * rr  # _clip_variance, written out
        if _TINY > big_r:
            big_r = _TINY
        if _HUGE < big_r:
            big_r = _HUGE
        p00 = self._p00
        s = p00 + big_r
        nu = z - self._m0
        nis = nu * nu / s
        if not nis <= self._gate2 or nis == _INF:
            return self._refused(z, nu, big_r, lam, rr, dt)
        u = nu / math.sqrt(s)
        up, down = self._cusum
        weight = 1.0 / rr
        up += u - self._k
        down -= u + self._k
        clock = self._clock
        up_run = _run_add(self._up_run, z, weight, clock) if up > 0.0 else _EMPTY_RUN
        down_run = _run_add(self._down_run, z, weight, clock) if down > 0.0 else _EMPTY_RUN
        h = self._h
        alarm = up > h or down > h
        if alarm or self._frozen_noise:
            # An alarm: take the measurement with R as it is, then open the gain.
            new_alpha, new_lam, new_r = alpha, lam, big_r
        else:
            # S = P⁻ + λr depends on λ also through P⁻ (slope d00): S ≈ p' + r'λ near λ.
            p_fixed = p00 - self._d00 * lam
            new_alpha, new_lam = _noise_update(
                self._rho * alpha, lam, nu * nu, 0.0 if 0.0 > p_fixed else p_fixed,
                rr + self._d00)
            new_r = new_lam * rr
            if _TINY > new_r:
                new_r = _TINY
            if _HUGE < new_r:
                new_r = _HUGE

        # The Kalman update with the measurement variance new_r.
        s = p00 + new_r
        k0 = p00 / s
        g = new_r / s
        p01 = self._p01
        m0 = self._m0 + k0 * nu
        m1 = self._m1 + p01 / s * nu
        if not (-_INF < m0 < _INF and -_INF < m1 < _INF and -_INF < new_alpha * new_lam < _INF):
            row = self._refused(z, nu, new_r, lam, rr, dt)  # not finite
            if row[4] or not alarm:
                return row
            # A run of refusals restarted the value: the alarm still opens the gain.
        else:
            self._alpha, self._noise_factor = new_alpha, new_lam
            self._cusum = (0.0 if 0.0 > up else up, 0.0 if 0.0 > down else down)
            self._up_run, self._down_run = up_run, down_run
            self._gated_run = _EMPTY_RUN
            self._run_n = 0
            self._run_side = 0
            self._gate_recent *= _RECENT
            f = _STAT_FORGETTING  # _statistics(nis, False)
            self._gate_sum = f * self._gate_sum + 0.0
            self._gate_weight = f * self._gate_weight + 1.0
            nis_sum = f * self._nis_sum + nis
            if -_MAX_FLOAT > nis_sum:
                nis_sum = -_MAX_FLOAT
            self._nis_sum = _MAX_FLOAT if _MAX_FLOAT < nis_sum else nis_sum
            self._nis_weight = f * self._nis_weight + 1.0
            self._m0, self._m1 = m0, m1
            self._p00 = p00 * g
            d00 = self._d00
            slope = d00 * g * g + k0 * k0 * rr  # _slope, written out
            if slope == slope:
                if -_MAX_FLOAT > slope:
                    slope = -_MAX_FLOAT
                self._d00 = _MAX_FLOAT if _MAX_FLOAT < slope else slope
            else:
                self._d00 = 0.0
            if self._rate:
                d01 = self._d01
                self._d01 = _slope((d01 * new_r + p01 * rr * k0 - p01 * g * d00) / s)
                self._d11 = _slope(self._d11
                                   + (p01 * p01 * (d00 + rr) / s - 2.0 * p01 * d01) / s)
                p11 = max(self._p11 - p01 * p01 / s, 0.0)
                p01 *= g
                limit = math.sqrt(self._p00 * p11)
                self._p01 = min(max(p01, -limit), limit)
                self._p11 = p11
            self.n_updates += 1
            if not self._lo <= m0 <= self._hi:
                self._bound()
            if not alarm:
                # _output: the phase is _TRACKING.
                lam_r = new_lam * self._last_r
                if _TINY > lam_r:
                    lam_r = _TINY
                if _HUGE < lam_r:
                    lam_r = _HUGE
                return self._m0, math.sqrt(self._p00), math.sqrt(lam_r), nu, False, False
        # The alarm: open the gain by the shift the measurements since the
        # statistic last left 0 point to (Page 1954).
        weight, mean, time = up_run if up > h else down_run
        age = self._clock - time
        shift = mean + self._m1 * age - self._m0
        # The rate took part of the shift on over the run: let it move as much.
        self._inflate(max(shift * shift, big_r), _square(shift / (age + dt)))
        return self._output(nu, False, True)

    def _start_noise(self, r: float | None) -> None:
        """At the first valid measurement: the noise prior, or the warm-up buffer."""
        s = self.settings
        self._mode = "plain" if r is None else "hint"
        alpha = 0.5 * s.noise_weight
        if r is not None:
            self._alpha, self._noise_factor = alpha, 1.0
        elif s.measurement_noise is not None:
            self._alpha, self._noise_factor = alpha, s.measurement_noise
        else:
            self._buffer = []

    def _output(
        self, innovation: float, gated: bool, step: bool
    ) -> _Row:
        if self._phase == _EMPTY:
            value = _NAN if self.initial_value is None else self.initial_value
            std = _NAN
        else:
            value = self._m0
            std = math.sqrt(self._p00)
        lam = self._noise_factor
        mstd = _NAN if lam is None else math.sqrt(_clip_variance(lam * self._last_r))
        return value, std, mstd, innovation, gated, step

    def _predict(self, dt: float) -> None:
        q = self._q
        if self._rate:
            p11 = self._p11
            p01 = self._p01
            self._m0 = _finite(self._m0 + dt * self._m1)
            p00 = self._p00 + dt * (2.0 * p01 + dt * p11) + q * dt * dt * dt / 3.0
            self._p00 = min(max(p00, 0.0), _HUGE)
            self._p01 = p01 + dt * p11 + 0.5 * q * dt * dt
            self._p11 = min(p11 + q * dt, _HUGE)
            d11 = self._d11
            self._d00 = _slope(self._d00 + dt * (2.0 * self._d01 + dt * d11))
            self._d01 = _slope(self._d01 + dt * d11)
            if self._bounded:
                self._bound()
        else:
            self._p00 = min(self._p00 + q * dt, _HUGE)

    def _bound(self) -> None:
        """Project the mean into the bounds (in the metric of ``P⁻¹``) [4]_.

        The value is clipped; the rate moves with it through their covariance
        (the mean of the state given the clipped value). ``P`` is kept.
        """
        m0 = self._m0
        if self._lo <= m0 <= self._hi:
            return
        clipped = min(max(m0, self._lo), self._hi)
        if self._rate and self._p00 > 0.0:
            self._m1 = _finite(self._m1 + self._p01 / self._p00 * (clipped - m0))
        self._m0 = clipped

    def _inflate(self, value_var: float, rate_var: float) -> None:
        """Open the gain: add ``value_var`` to the value's variance (``rate_var`` to the rate's)."""
        self._p00 = min(self._p00 + value_var, _HUGE)
        if self._rate:
            self._p11 = min(self._p11 + rate_var, _HUGE)
        self._cusum = (0.0, 0.0)
        self._up_run = self._down_run = self._gated_run = _EMPTY_RUN
        self._run_n = 0
        self._run_side = 0
        self.n_steps += 1

    def _restart(self, run: tuple[float, float, float], lam: float) -> None:
        """Open the gain: the value restarts from the mean of ``run``.

        The mean is moved on to now with the rate; its variance is ``λ/Σw``
        (plus the rate's share). The refused measurements have not touched the
        rate, which is kept.
        """
        weight, mean, time = run
        age = self._clock - time
        self._m0 = _finite(mean + self._m1 * age)
        self._p00 = _clip_variance(lam / weight + self._p11 * age * age)
        self._d00 = 1.0 / weight
        self._d01 = 0.0
        self._p01 = 0.0
        self._cusum = (0.0, 0.0)
        self._up_run = self._down_run = self._gated_run = _EMPTY_RUN
        self._run_n = 0
        self._run_side = 0
        self.n_steps += 1

    def _statistics(self, nis: float | None, gated: bool) -> None:
        """Recent gated fraction and, for an accepted measurement, mean ``ν²/S``."""
        f = _STAT_FORGETTING
        self._gate_sum = f * self._gate_sum + (1.0 if gated else 0.0)
        self._gate_weight = f * self._gate_weight + 1.0
        if nis is not None:
            self._nis_sum = _finite(f * self._nis_sum + nis)
            self._nis_weight = f * self._nis_weight + 1.0

    def _noise(self) -> tuple[float, float]:
        alpha, lam = self._alpha, self._noise_factor
        assert alpha is not None and lam is not None
        return alpha, lam

    def _first(self, z: float, rr: float) -> _Row:
        """The first valid measurement: initialises the value (or updates its prior)."""
        big_r = _clip_variance(self._noise()[1] * rr)
        innovation = _NAN
        if self._phase == _PRIOR_VALUE:
            p = self._p00
            innovation = z - self._m0
            m0 = self._m0 + p / (p + big_r) * innovation
            if not math.isfinite(m0):
                self.n_gated += 1
                self._statistics(None, True)
                return self._output(innovation, True, False)
            self._m0, self._p00 = m0, p * (big_r / (p + big_r))
            self._d00 = rr * _square(p / (p + big_r))
        else:
            self._m0, self._p00 = z, big_r
            self._d00 = rr
        self._m1 = self._p01 = self._p11 = self._d01 = self._d11 = 0.0
        self._phase = _RATE_PENDING if self._rate else _TRACKING
        self._pending_dt = 0.0
        self.n_updates += 1
        self._statistics(None, False)
        self._bound()
        return self._output(innovation, False, False)

    def _measure_rate(self, z: float, rr: float) -> _Row:
        """Second measurement of a rate model: two-point initialisation [5]_."""
        big_r = _clip_variance(self._noise()[1] * rr)
        dt = self._pending_dt
        innovation = z - self._m0
        m1 = innovation / dt
        dt2 = max(dt * dt, _TINY)
        p11 = (self._p00 + big_r) / dt2 + self._q * dt / 3.0
        if not (math.isfinite(m1) and p11 < _HUGE):
            self.n_gated += 1
            self._statistics(None, True)
            return self._output(innovation, True, False)
        self._m0, self._m1 = z, m1
        self._p00, self._p01, self._p11 = big_r, big_r / dt, p11
        self._d11 = _slope((self._d00 + rr) / dt2)
        self._d00, self._d01 = rr, _slope(rr / dt)
        self._phase = _TRACKING
        self._pending_dt = 0.0
        self.n_updates += 1
        self._statistics(None, False)
        self._bound()
        return self._output(innovation, False, False)

    def _refused(
        self, z: float, nu: float, big_r: float, lam: float, rr: float, dt: float
    ) -> _Row:
        """A measurement outside the gate: the state stays; a run of them is a step."""
        side = 1 if nu > 0.0 else -1
        weight = 1.0 / rr
        # One run if they agree with one another better than with the state (the
        # second test keeps a too small R from splitting a real step into runs of 1).
        run_weight, run_mean, _ = self._gated_run
        if self._run_n and side == self._run_side and abs(z - run_mean) <= max(
            self._gate * math.sqrt(big_r + lam / run_weight), 0.5 * abs(nu)
        ):
            self._run_n += 1
            self._gated_run = _run_add(self._gated_run, z, weight, self._clock)
        else:
            self._run_side = side
            self._run_n = 1
            self._gated_run = _run_add(_EMPTY_RUN, z, weight, self._clock)
        if self._run_n >= GATED_RUN:
            self._statistics(None, False)
            self._restart(self._gated_run, lam)
            self.n_updates += 1
            self._bound()
            return self._output(nu, False, True)
        self.n_gated += 1
        self._statistics(None, True)
        self._gate_recent = _RECENT * self._gate_recent + (1.0 - _RECENT)
        if self._gate_recent > _SUSTAINED and self._run_n == 1 and not self._frozen_noise:
            # Refused again and again, on both sides (a run on one side is a
            # step, not noise): R is too small for these
            # data (a rig's noise prior on a rough road), and refused
            # measurements never teach it. Take each as a censored one, at the
            # gate: R grows until the measurements pass, and an isolated
            # outlier (which never makes the refusals sustained) changes nothing.
            alpha, lam = self._noise()
            p00, d00 = self._p00, self._d00
            alpha_new, lam_new = _noise_update(
                self._rho * alpha, lam, self._gate2 * (p00 + big_r), max(p00 - d00 * lam, 0.0),
                rr + d00,
            )
            if math.isfinite(alpha_new * lam_new):
                self._alpha, self._noise_factor = alpha_new, lam_new
        return self._output(nu, True, False)

    # ---------------------------------------------------------------- warm-up

    def _warmup_noise(self) -> float | None:
        """``λ₀`` from the spread of the buffered measurements (None with fewer than 2).

        The sample variance about their mean (their least-squares line, with a
        rate), after leaving out, one at a time and at most a quarter of them,
        those further than :data:`_SCREEN` σ of the others from the others' fit.
        Without a rate, the spread the random walk itself adds, ``Q(n+1)/6``,
        is taken off (keeping at least a quarter, which errs on the safe side).
        """
        buffer = self._buffer
        assert buffer is not None
        n = len(buffer)
        if n < 2:
            return None
        ts, zs, ws = [], [], []
        t = 0.0
        for z, dt, r in buffer:
            t += dt
            ts.append(t)
            zs.append(z)
            ws.append(1.0 if r is None else 1.0 / r)
        kept = list(range(n))
        for _ in range(n // 4):
            line = self._rate and len(kept) >= 6
            if len(kept) < (6 if line else 5):  # the others' spread needs 3 degrees of freedom
                break
            fit = _weighted_fit([ts[i] for i in kept], [zs[i] for i in kept],
                                [ws[i] for i in kept], line)
            worst = max(kept, key=lambda i: ws[i] * _square(zs[i] - fit(ts[i])))
            rest = [i for i in kept if i != worst]
            fit = _weighted_fit([ts[i] for i in rest], [zs[i] for i in rest],
                                [ws[i] for i in rest], line)
            spread = _residual_variance(rest, ts, zs, ws, fit, 2 if line else 1)
            if not ws[worst] * _square(zs[worst] - fit(ts[worst])) > (
                _SCREEN * _SCREEN * spread * (1.0 + 1.0 / len(rest))
            ):
                break
            kept = rest
        line = self._rate and len(kept) >= 4
        fit = _weighted_fit([ts[i] for i in kept], [zs[i] for i in kept],
                            [ws[i] for i in kept], line)
        lam = _residual_variance(kept, ts, zs, ws, fit, 2 if line else 1)
        if not self._rate and n > 1:
            walk = self._q * (ts[-1] - ts[0]) / (n - 1) * (len(kept) + 1) / 6.0 * sum(ws) / n
            lam = max(lam - walk, 0.25 * lam)
        return _clip_variance(lam) if lam == lam else _HUGE

    def _replay(self, extra_dt: float) -> tuple[KalmanTracker, _Row] | None:
        """Filter the buffered measurements from the start with the warm-up noise level."""
        lam = self._warmup_noise()
        if lam is None:
            return None
        scratch = KalmanTracker(self.settings, self.initial_value)
        scratch._mode = self._mode
        scratch._alpha, scratch._noise_factor = _WARMUP_ALPHA, lam
        scratch._frozen_noise = True
        assert self._buffer is not None
        out: _Row = (_NAN, _NAN, _NAN, _NAN, False, False)
        for z, dt, r in self._buffer:
            out = scratch._update(z, dt, r, True)
        scratch._frozen_noise = False
        if extra_dt > 0.0:
            out = scratch._update(_NAN, extra_dt, None, False)
        return scratch, out

    def _warmup(
        self, z: float, dt: float, r: float | None, ok: bool
    ) -> _Row:
        buffer = self._buffer
        assert buffer is not None
        if ok:
            buffer.append((z, self._pending_dt + dt, r))
            self._pending_dt = 0.0
        else:
            self._pending_dt = _finite(self._pending_dt + dt)
        replay = self._replay(self._pending_dt)
        if replay is None:  # one measurement: nothing is known of its noise yet
            if self.settings.initial_std is not None:
                value, std = self._m0, math.sqrt(self._p00)
            elif buffer:
                value, std = min(max(buffer[0][0], self._lo), self._hi), _NAN
            else:
                value, std = _NAN if self.initial_value is None else self.initial_value, _NAN
            self._warm_value, self._warm_std = value, std
            innovation = _NAN
            return value, std, _NAN, innovation, False, False
        scratch, out = replay
        if len(buffer) >= WARMUP_MEASUREMENTS:
            self.set_state(scratch.get_state())
            self._buffer = None
        else:
            self._warm_value, self._warm_std = float(out[0]), float(out[1])
        return out
