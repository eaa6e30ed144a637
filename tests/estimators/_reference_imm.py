"""The trackers' per-revolution code as it was before it was written for speed.

A frozen copy of :class:`~smarttire.estimators.tracking.KalmanTracker`,
:class:`~smarttire.estimators.multiple_model.MultipleModelTracker` and the
runner's load and tread depth loop (``ModelRunner._track_load_tread``), taken
when the per-revolution code was rewritten with the attribute look-ups hoisted
and the small methods inlined. The tests (``test_tracker_reference.py``) and
``benchmarks/bench_trackers.py`` run it beside the package's code: the two
must give the same numbers, bit for bit, and share one state format. Do not
edit it to follow a change of the trackers' behaviour: a deliberate change of
the numbers replaces this file by a copy of the new code (or, for a small
one, writes the change here in the same plain style: a fallback measured with
no learned offset brings its bias into ``load_std``; the tread depth method's
``tread_bias`` is added to ``tread_depth_std``; with ``tracking.pressure_std``,
the pressure channel's share of the load is added to ``load_std``).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from smarttire.estimators.runner import (
    _MEAN_ABS_TO_STD,
    CORRELATION_FORGETTING,
    MAX_CORRELATION,
    OFFSET_FORGETTING,
    OFFSET_MIN_WEIGHT,
    ModelRunner,
)
from smarttire.estimators.tracking import TrackerRun, TrackerSettings, TrackerStep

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
    for _ in range(_VB_ITERATIONS):
        big_s = max(p + r * lam, _TINY)
        w = min(r * lam / big_s, 1.0)  # share of the innovation variance due to the noise
        t = nu2 / big_s
        ratio = lam0 / lam  # β/(αλ)
        f1 = alpha * (ratio - 1.0) + 0.5 * w * (t - 1.0)
        f2 = -alpha * ratio + 0.5 * w * ((1.0 - 2.0 * w) * t - (1.0 - w))
        dy = -f1 / f2 if f2 < 0.0 else math.copysign(1.0, f1)
        if not dy == dy:
            return alpha, lam0
        dy = min(max(dy, -2.0), 2.0)
        lam = min(max(lam * math.exp(dy), _TINY), _HUGE)
        if abs(dy) <= _VB_TOLERANCE:
            break
    big_s = max(p + r * lam, _TINY)
    w = min(r * lam / big_s, 1.0)
    t = nu2 / big_s
    # Curvature at the mode: α + w(1 - w/2) - w(1 - w)t, at most α + 1/2.
    alpha_new = max(alpha + w * (1.0 - 0.5 * w) - w * (1.0 - w) * t, alpha, _ALPHA_MIN)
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
    return total, _finite(mean + f * (z - mean)), mean_time + f * (time - mean_time)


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
        out = np.array(rows, dtype=np.float64).reshape(-1, 6)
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
        self._clock = _finite(self._clock + dt)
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
                    rr = min(max(r, _TINY), _HUGE)
                else:
                    ok = False
            if ok and self._alpha is None and self._buffer is None:
                self._start_noise(r)
        if self._buffer is not None:
            return self._warmup(z, dt, rr if r is not None else None, ok)
        if ok:
            self._last_r = rr
        phase = self._phase
        if phase == _TRACKING:
            self._predict(dt)
            if ok:
                return self._measure(z, rr, dt)
        elif phase == _RATE_PENDING:
            self._pending_dt = _finite(self._pending_dt + dt)
            if ok:
                return self._measure_rate(z, rr)
        elif ok:
            return self._first(z, rr)
        return self._output(_NAN, False, False)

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

    def _measure(self, z: float, rr: float, dt: float) -> _Row:
        """Gate, CUSUM, variational-Bayes noise update and Kalman update."""
        alpha, lam = self._noise()
        big_r = _clip_variance(lam * rr)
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
        up_run = _run_add(self._up_run, z, weight, self._clock) if up > 0.0 else _EMPTY_RUN
        down_run = _run_add(self._down_run, z, weight, self._clock) if down > 0.0 else _EMPTY_RUN
        cusum = (max(up, 0.0), max(down, 0.0), up_run, down_run)
        if up > self._h or down > self._h:
            # Take the measurement (R as it is), then open the gain by the shift the
            # measurements since the statistic last left 0 point to (Page 1954).
            row = self._accept(z, rr, dt, nu, nis, cusum, big_r, (alpha, lam))
            if row[4]:  # refused after all (not finite)
                return row
            weight, mean, time = up_run if up > self._h else down_run
            age = self._clock - time
            shift = mean + self._m1 * age - self._m0
            # The rate took part of the shift on over the run: let it move as much.
            self._inflate(max(shift * shift, big_r), _square(shift / (age + dt)))
            return self._output(nu, False, True)
        if self._frozen_noise:
            return self._accept(z, rr, dt, nu, nis, cusum, big_r, (alpha, lam))
        # S = P⁻ + λr depends on λ also through P⁻ (slope d00): S ≈ p' + r'λ near λ.
        d00 = self._d00
        alpha_new, lam = _noise_update(
            self._rho * alpha, lam, nu * nu, max(p00 - d00 * lam, 0.0), rr + d00
        )
        big_r = _clip_variance(lam * rr)
        return self._accept(z, rr, dt, nu, nis, cusum, big_r, (alpha_new, lam))

    def _accept(
        self,
        z: float,
        rr: float,
        dt: float,
        nu: float,
        nis: float,
        cusum: tuple[float, float, tuple[float, float, float], tuple[float, float, float]],
        big_r: float,
        noise: tuple[float, float],
    ) -> _Row:
        """Kalman update with the measurement variance ``big_r``; new CUSUM and noise sums."""
        p00 = self._p00
        s = p00 + big_r
        k0 = p00 / s
        g = big_r / s
        p01 = self._p01
        m0 = self._m0 + k0 * nu
        m1 = self._m1 + p01 / s * nu
        if not (math.isfinite(m0) and math.isfinite(m1) and math.isfinite(noise[0] * noise[1])):
            return self._refused(z, nu, big_r, self._noise()[1], rr, dt)
        self._alpha, self._noise_factor = noise
        self._cusum = cusum[:2]
        self._up_run, self._down_run = cusum[2], cusum[3]
        self._gated_run = _EMPTY_RUN
        self._run_n = 0
        self._run_side = 0
        self._gate_recent *= _RECENT
        self._statistics(nis, False)
        self._m0, self._m1 = m0, m1
        self._p00 = p00 * g
        d00 = self._d00
        self._d00 = _slope(d00 * g * g + k0 * k0 * rr)
        if self._rate:
            d01 = self._d01
            self._d01 = _slope((d01 * big_r + p01 * rr * k0 - p01 * g * d00) / s)
            self._d11 = _slope(self._d11 + (p01 * p01 * (d00 + rr) / s - 2.0 * p01 * d01) / s)
            p11 = max(self._p11 - p01 * p01 / s, 0.0)
            p01 *= g
            limit = math.sqrt(self._p00 * p11)
            self._p01 = min(max(p01, -limit), limit)
            self._p11 = p11
        self.n_updates += 1
        self._bound()
        return self._output(nu, False, False)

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


# -- multiple_model.py ------------------------------------------------------------
DIFFERENCE_CAP = 9.0
#: Latest squared second differences whose median scales the cap (an outlier
#: spoils three consecutive ones; seven outvote them).
DIFFERENCE_MEDIAN = 7
_MEDIAN_CHI2_1 = 0.4549364
#: Valid measurements whose mean starts the state (and whose differences
#: start the noise estimate, with the prior).
START_MEASUREMENTS = 5
#: Forgetting of the short record of refusals (memory about 5 measurements) and
#: the share above which refusals count as sustained (R too small).
_RECENT = 0.8
_SUSTAINED = 0.3
#: Forgetting of the innovation statistics (memory about 100 measurements).
_STAT_FORGETTING = 0.99
_NAN = math.nan
_TINY = 1e-300

_MM_STATE_KEYS = (
    "x", "p", "mu", "lam_sum", "lam_weight", "noise_started", "hist", "recent_d2",
    "run", "run_side",
    "recent", "nis_sum", "nis_weight", "gate_sum", "gate_weight", "last_r",
    "warm", "n_updates", "n_gated", "n_steps",
)


def make_tracker(settings: TrackerSettings) -> KalmanTracker | MultipleModelTracker:
    """The tracker the settings describe: multiple models when they list
    ``process_noises``, else the single adaptive :class:`KalmanTracker`."""
    if settings.process_noises:
        return MultipleModelTracker(settings)
    return KalmanTracker(settings)


class MultipleModelTracker(TrackerBase):
    """Interacting multiple-model tracker of one quantity (see the module docstring).

    Parameters
    ----------
    settings : TrackerSettings
        ``process_noises`` (at least two) gives the models; ``measurement_noise``,
        ``noise_weight``, ``noise_forgetting``, ``gate``, ``lower``, ``upper`` and
        ``switch_rate`` are used as their docstrings say. ``process_noise``,
        ``rate``, the CUSUM settings and ``initial_std`` are not used.

    Attributes
    ----------
    n_updates, n_gated, n_steps : int
        Measurements taken, refused, and steps found.
    """

    def __init__(self, settings: TrackerSettings) -> None:
        if not isinstance(settings, TrackerSettings):
            raise ValueError(f"settings must be TrackerSettings, not {type(settings).__name__}")
        if len(settings.process_noises) < 2:
            raise ValueError("a multiple-model tracker needs at least two process_noises")
        self.settings = settings
        self._q = tuple(float(q) for q in settings.process_noises)
        self._m = len(self._q)
        self._rho = settings.noise_forgetting
        self._gate2 = settings.gate * settings.gate
        self._lo, self._hi = settings.lower, settings.upper
        self._switch = settings.switch_rate
        self.reset()

    def reset(self) -> MultipleModelTracker:
        """Forget everything but the settings (the noise prior included)."""
        m = self._m
        self._x = [_NAN] * m
        self._p = [0.0] * m
        self._mu = [1.0 / m] * m
        # λ: R itself without per-revolution variances; with them, the factor
        # on them. Its prior is set by the first measurement (_start_noise).
        self._lam_sum = self._lam_weight = 0.0
        self._noise_started = False
        #: The last two measurements taken: (z, r) pairs, r = 0 without own variances.
        self._hist: list[list[float]] = []
        self._recent_d2: list[float] = []
        self._run: list[float] = []  # the latest refused measurements, on one side
        self._run_side = 0
        self._recent = 0.0
        self._nis_sum = self._nis_weight = 0.0
        self._gate_sum = self._gate_weight = 0.0
        self._last_r = _NAN
        #: Measurements before R is known (no prior): held as a running mean.
        self._warm: list[float] = []
        self.n_updates = self.n_gated = self.n_steps = 0
        return self

    # -- state ---------------------------------------------------------------------------
    def get_state(self) -> dict[str, Any]:
        """JSON-ready state; :meth:`set_state` resumes bit for bit."""
        state = self._state(_MM_STATE_KEYS)
        state["kind"] = "multiple_model"
        state["models"] = self._m
        return state

    def set_state(self, state: Mapping[str, Any]) -> MultipleModelTracker:
        """Restore :meth:`get_state` (of a tracker with the same settings)."""
        missing = [key for key in (*_MM_STATE_KEYS, "models") if key not in state]
        if missing or state.get("kind") != "multiple_model":
            raise ValueError("not the state of a multiple-model tracker"
                             + (f" (lacks {', '.join(missing)})" if missing else ""))
        if int(state["models"]) != self._m:
            raise ValueError(f"tracker state has {state['models']} models, the settings {self._m}")

        def num(x: Any) -> float:
            return _NAN if x is None else float(x)

        def vector(key: str) -> list[float]:
            values = [num(v) for v in state[key]]
            if len(values) != self._m:
                raise ValueError(f"tracker state: {key} must hold {self._m} numbers")
            return values

        self._x, self._p, self._mu = vector("x"), vector("p"), vector("mu")
        self._hist = [[num(z), num(r)] for z, r in state["hist"]][-2:]
        self._recent_d2 = [num(v) for v in state["recent_d2"]][-DIFFERENCE_MEDIAN:]
        self._run = [num(v) for v in state["run"]][-GATED_RUN:]
        for key in ("lam_sum", "lam_weight", "recent", "nis_sum", "nis_weight",
                    "gate_sum", "gate_weight", "last_r"):
            setattr(self, "_" + key, num(state[key]))
        self._run_side = int(state["run_side"])
        self._noise_started = bool(state["noise_started"])
        self._warm = [num(v) for v in state["warm"]]
        self.n_updates = int(state["n_updates"])
        self.n_gated = int(state["n_gated"])
        self.n_steps = int(state["n_steps"])
        return self

    # -- properties ----------------------------------------------------------------------
    @property
    def value(self) -> float:
        """The mixture's value [unit] (NaN before any measurement)."""
        if self._warm:
            return self._bound(sum(self._warm) / len(self._warm))
        if self._x[0] != self._x[0]:
            return _NAN
        return self._mean()

    @property
    def std(self) -> float:
        """The mixture's σ [unit] (NaN while unknown)."""
        if self._warm or self._x[0] != self._x[0]:
            return _NAN
        return math.sqrt(self._variance(self.value))

    @property
    def mode_probabilities(self) -> tuple[float, ...]:
        """Each model's probability, in the order of ``process_noises``."""
        return tuple(self._mu)

    @property
    def measurement_std(self) -> float:
        """``√R`` of the latest measurement [unit] (NaN while unknown)."""
        return math.sqrt(self._last_r) if self._last_r == self._last_r else _NAN

    # -- update --------------------------------------------------------------------------
    def update(self, z: float, dt: float, r: float | None = None,
               valid: bool = True) -> TrackerStep:
        """One revolution: mix, predict over ``dt``, then take ``z`` unless refused.

        ``r``, the measurement's own variance [unit²] if the estimator has one
        (added to the learned noise; None counts as 0); ``valid`` False for a
        revolution with a sensor fault (predict only).
        """
        return TrackerStep(*self._update(float(z), float(dt), r, bool(valid)))

    # -- internals -----------------------------------------------------------------------
    def _mean(self) -> float:
        """The mixture's mean, inside the bounds (each model's is; the sum of
        the mode probabilities may miss 1 by a rounding)."""
        return self._bound(sum(m * x for m, x in zip(self._mu, self._x, strict=True)))

    def _variance(self, mean: float) -> float:
        return sum(m * (p + (x - mean) ** 2)
                   for m, p, x in zip(self._mu, self._p, self._x, strict=True))

    def _bound(self, x: float) -> float:
        return min(max(x, self._lo), self._hi)

    def _start_noise(self, has_own: bool) -> None:
        """The noise prior, at the first measurement: the calibration's R₀ if
        there is one; else, with the estimator's own variances, that they are
        right (λ = 0); else none (the first three measurements start it)."""
        self._noise_started = True
        w0 = self.settings.noise_weight
        prior = self.settings.measurement_noise
        if prior is None and has_own:
            prior = 0.0
        if prior is not None:
            self._lam_sum, self._lam_weight = w0 * prior, w0

    def _noise(self, r: float) -> float:
        """R of a measurement with own variance r (0 without one); NaN while unknown."""
        if self._lam_weight <= 0.0:
            return _NAN
        return max(max(self._lam_sum / self._lam_weight, 0.0) + r, _TINY)

    def _learn_noise(self, z: float, r: float, cap: bool = True) -> None:
        """Add the measurement to the difference estimate of R (or λ)."""
        hist = self._hist
        if len(hist) == 2:
            (z0, r0), (z1, r1) = hist
            d = z - 2.0 * z1 + z0
            own = r + 4.0 * r1 + r0
            d2 = d * d
            recent = self._recent_d2
            if cap and len(recent) == DIFFERENCE_MEDIAN:
                median = sorted(recent)[DIFFERENCE_MEDIAN // 2]
                capped = min(d2, DIFFERENCE_CAP / _MEDIAN_CHI2_1 * median)
            else:
                capped = d2
            recent.append(d2)
            if len(recent) > DIFFERENCE_MEDIAN:
                recent.pop(0)
            term = (capped - own) / 6.0
            rho = self._rho
            self._lam_sum = rho * self._lam_sum + term
            self._lam_weight = rho * self._lam_weight + 1.0
            hist.pop(0)
        hist.append([z, r])

    def _mix_predict(self, dt: float) -> None:
        """The IMM's mixing and prediction, in O(m) per model instead of O(m²).

        With the Markov matrix ``stay`` on the diagonal and ``move`` elsewhere,
        model j's mixing weights are ``a·μ_i`` (i ≠ j) and ``b·μ_j``, with
        ``c_j = (move·Σμ + (stay − move)·μ_j)/Σμ``, ``a = move/(Σμ·c_j)`` and
        ``b = stay/(Σμ·c_j)``; so the mixed mean and variance need only the
        sums ``Σ μ_i·x_i`` and ``Σ μ_i·(p_i + x_i²)`` (taken about the mixture's
        mean, so nothing large cancels).
        """
        m, mu, x, p = self._m, self._mu, self._x, self._p
        switch = 1.0 - math.exp(-self._switch * dt) if m > 1 else 0.0
        stay, move = 1.0 - switch, switch / (m - 1) if m > 1 else 0.0
        total = sum(mu)
        centre = sum(mi * xi for mi, xi in zip(mu, x, strict=True)) / total
        d = [xi - centre for xi in x]
        s1 = sum(mi * di for mi, di in zip(mu, d, strict=True))
        s2 = sum(mi * (pi + di * di) for mi, pi, di in zip(mu, p, d, strict=True))
        new_mu, new_x, new_p = [], [], []
        q = self._q
        for j in range(m):
            c = max((move * total + (stay - move) * mu[j]) / total, _TINY)
            a, b = move / (total * c), stay / (total * c)
            own = (b - a) * mu[j]
            dj = a * s1 + own * d[j]
            pj = a * s2 + own * (p[j] + d[j] * d[j]) - dj * dj
            new_mu.append(c)
            new_x.append(centre + dj)
            new_p.append(max(pj, 0.0) + q[j] * dt)
        self._mu, self._x, self._p = new_mu, new_x, new_p

    def _start(self, value: float, variance: float) -> None:
        m = self._m
        self._x = [self._bound(value)] * m
        self._p = [variance] * m
        self._mu = [1.0 / m] * m

    def _update(self, z: float, dt: float, r: float | None,
                valid: bool) -> tuple[float, float, float, float, bool, bool]:
        own = 0.0
        if r is not None:
            own = float(r)
            if not (own > 0.0 and math.isfinite(own)):
                valid = False
        measured = valid and math.isfinite(z)
        if measured and not self._noise_started:
            self._start_noise(r is not None)
        if self._x[0] != self._x[0]:
            return self._before_start(z, own, measured)
        self._mix_predict(dt)
        if not measured:
            return self._output(_NAN, False, False)
        rr = self._noise(own)
        self._last_r = rr
        mean = self._mean()
        nu = z - mean
        nis = nu * nu / (self._variance(mean) + rr)
        # An outlier is a measurement that no model finds plausible: a step
        # that the fastest model can follow is not refused.
        gated = nis > self._gate2 and all(
            (z - x) ** 2 > self._gate2 * (p + rr)
            for x, p in zip(self._x, self._p, strict=True))
        self._gate_sum = _STAT_FORGETTING * self._gate_sum + float(gated)
        self._gate_weight = _STAT_FORGETTING * self._gate_weight + 1.0
        self._recent = _RECENT * self._recent + (1.0 - _RECENT) * float(gated)
        if gated:
            return self._refused(z, own, nu, rr)
        self._run, self._run_side = [], 0
        self._nis_sum = _STAT_FORGETTING * self._nis_sum + nis
        self._nis_weight = _STAT_FORGETTING * self._nis_weight + 1.0
        self._take(z, rr)
        self._learn_noise(z, own)
        self.n_updates += 1
        return self._output(nu, False, False)

    def _take(self, z: float, rr: float) -> None:
        """Each model's Kalman update and the modes' likelihoods."""
        logs = []
        for j in range(self._m):
            sj = self._p[j] + rr
            nu = z - self._x[j]
            logs.append(-0.5 * (nu * nu / sj + math.log(sj)))
            k = self._p[j] / sj
            self._x[j] = self._bound(self._x[j] + k * nu)
            self._p[j] = max(self._p[j] * (1.0 - k), _TINY)
        top = max(logs)
        weights = [mu * math.exp(lg - top) for mu, lg in zip(self._mu, logs, strict=True)]
        total = sum(weights)
        self._mu = [w / total for w in weights]

    def _refused(self, z: float, own: float, nu: float,
                 rr: float) -> tuple[float, float, float, float, bool, bool]:
        self.n_gated += 1
        side = 1 if nu > 0 else -1
        if side != self._run_side:
            self._run, self._run_side = [], side
        self._run = [*self._run, z][-GATED_RUN:]
        if self._recent > _SUSTAINED:
            # Refusals on both sides, sustained: R is too small for these data.
            self._learn_noise(z, own)
        run = self._run
        if len(run) >= GATED_RUN:
            n = len(run)
            mean = sum(run) / n
            spread = sum((v - mean) ** 2 for v in run) / n
            if spread <= self._gate2 * rr:  # the run agrees with itself: a step
                self._start(mean, rr / n)
                self._hist = []
                self._run, self._run_side = [], 0
                self.n_steps += 1
                return self._output(nu, True, True)
        return self._output(nu, True, False)

    def _before_start(self, z: float, own: float,
                      measured: bool) -> tuple[float, float, float, float, bool, bool]:
        """Until the state starts: the first :data:`START_MEASUREMENTS` valid
        measurements are held as their running mean (σ from R where known)
        and start every model at their mean. A start from one measurement
        would carry its error into the slow models for as long as the noise
        prior, a rig's and too small for a road, makes it look precise."""
        if not measured:
            if self._warm:
                return (self.value, self._warm_std(own), self.measurement_std, _NAN,
                        False, False)
            return (_NAN, _NAN, _NAN, _NAN, False, False)
        self.n_updates += 1
        self._warm.append(z)
        self._learn_noise(z, own, cap=False)
        self._last_r = self._noise(own)
        if len(self._warm) < START_MEASUREMENTS:
            return (self.value, self._warm_std(own), self.measurement_std, _NAN, False, False)
        # Their spread about their mean is a second estimate of the noise,
        # with n - 1 degrees of freedom (the few differences have fewer): pooled
        # with the rest, so that the noise is near its level from the start.
        n = len(self._warm)
        mean = sum(self._warm) / n
        spread = sum((v - mean) ** 2 for v in self._warm) / (n - 1) - own
        if spread > 0.0:
            self._lam_sum += (n - 1) * spread
            self._lam_weight += n - 1
        rr = self._noise(own)
        self._last_r = rr
        self._warm = []
        self._start(self._bound(mean), rr / n)
        return self._output(_NAN, False, False)

    def _warm_std(self, own: float) -> float:
        rr = self._noise(own)
        return math.sqrt(rr / len(self._warm)) if rr == rr and self._warm else _NAN

    def _output(self, nu: float, gated: bool,
                step: bool) -> tuple[float, float, float, float, bool, bool]:
        mean = self._mean()
        return (mean, math.sqrt(self._variance(mean)), self.measurement_std, nu, gated, step)


class ReferenceRunner(ModelRunner):
    """:class:`~smarttire.estimators.runner.ModelRunner` with the old trackers and loop."""

    def reset(self) -> ReferenceRunner:
        super().reset()
        tracking = self.model.tracking
        self.load_tracker = make_tracker(tracking.load)  # type: ignore[assignment]
        self.contact_tracker = make_tracker(replace(tracking.load, measurement_noise=None))  # type: ignore[assignment]
        self.tread_tracker = KalmanTracker(self._tread_settings)  # type: ignore[assignment]
        return self

    def _track_load_tread(self, load_m: Any, tread_m: Any, dt: np.ndarray,
                          valid: np.ndarray,
                          fallbacks: list[tuple[str, Any, float]] | None = None,
                          pressure_step: tuple[list[float], list[float]] | None = None,
                          ) -> dict[str, Any]:
        """The load and tread depth trackers, revolution by revolution, coupled
        where a measurement depends on the other's tracked value.

        Where the chosen load method has no measurement on a valid revolution
        (its sensor axis lost), the first fallback that has one stands in. On
        every revolution where both measure, the runner learns the fallback's
        offset from the chosen method and the spread of their ratio
        (:data:`OFFSET_FORGETTING`): on the road a method's bias is not its
        bias on the rig, and the latest revolutions before the axis was lost
        say most about the ones after. The offset corrects the fallback, and
        the spread, once learned, is its extra noise (before, the difference
        of the two methods' CV errors). The tread depth, a slow state, learns
        only from clean revolutions: not from one whose load came from a
        fallback."""
        n = dt.size
        cols = {name: np.full(n, np.nan) for name in
                ("load", "load_std", "load_revolution", "load_revolution_std",
                 "tread_depth", "tread_depth_std")}
        gated = np.zeros(n, dtype=bool)
        used = np.zeros(n, dtype=bool)
        if load_m is None:
            return {"columns": cols, "gated": gated, "fallback": used}
        bias = self.model.tracking.load_bias
        la, lb = load_m.value.tolist(), load_m.slope.tolist()
        # A method's own per-revolution σ tells the tracker which revolutions
        # are better; a constant calibration residual would not, and on the
        # road it is too small (the rig has no road): the tracker learns R.
        lr = (load_m.std**2).tolist() if self._own_std("load") else [math.nan] * n
        # The fallbacks: values, slopes, CV-based extra variance, learned state.
        fbs = [(name, m.value.tolist(), m.slope.tolist(), cv_extra,
                self._offsets.setdefault(name, [0.0, 0.0, 0.0]),
                _MEAN_ABS_TO_STD * self._cv_error(name) / 100.0)
               for name, m, cv_extra in (fallbacks or [])]
        # Their larger noise is given to the multiple-model tracker (R = λ + r).
        additive = isinstance(self.load_tracker, MultipleModelTracker)
        rho_off = OFFSET_FORGETTING
        use_tread = tread_m is not None
        ta = tread_m.value.tolist() if use_tread else []
        tb = tread_m.slope.tolist() if use_tread else []
        tr = (tread_m.std**2).tolist() if use_tread and self._own_std("tread_depth") \
            else [math.nan] * n
        tread_init = self.model.tracking.initial_tread_depth
        tread_method = self._method("tread_depth")
        if tread_init is None and hasattr(tread_method, "range_"):
            tread_init = 0.5 * (tread_method.range_[0] + tread_method.range_[1])
        if tread_init is None:
            tread_init = math.nan
        load_tracker, tread_tracker = self.load_tracker, self.tread_tracker
        dts, ok = dt.tolist(), valid.tolist()
        load, load_std = cols["load"], cols["load_std"]
        meas, meas_std = cols["load_revolution"], cols["load_revolution_std"]
        tread, tread_std = cols["tread_depth"], cols["tread_depth_std"]
        sxx, sxy, e_prev = self._corr
        # The share of the estimate from a fallback with no learned offset,
        # and that fallback's bias σ (added when the fallback's bias was).
        fb_share, fb_bias = self._fallback_bias
        # The load method's latest relative sensitivity to the pressure.
        p_sens = self._pressure_sensitivity
        rho = CORRELATION_FORGETTING
        for k in range(n):
            unlearned = False
            t_now = tread_tracker.value
            if t_now != t_now:
                t_now = tread_init
            b = lb[k]
            z = la[k] + b * t_now if b != 0.0 else la[k]
            if pressure_step is not None and z == z and z != 0.0:
                d = pressure_step[0][k] + pressure_step[1][k] * t_now
                if d == d:
                    p_sens = d / z
            r = lr[k] if lr[k] == lr[k] and lr[k] > 0 else None
            if fbs and ok[k]:
                z_chosen = z
                for _, fa, fslope, cv_extra, st, own_bias in fbs:
                    zf = fa[k] + fslope[k] * t_now if fslope[k] != 0.0 else fa[k]
                    if not (zf == zf and zf != 0.0 and abs(zf) < math.inf):
                        continue
                    if z_chosen == z_chosen:
                        x = z_chosen / zf - 1.0
                        st[0], st[1], st[2] = (rho_off * st[0] + 1.0, rho_off * st[1] + x,
                                               rho_off * st[2] + x * x)
                    elif not used[k]:
                        w = st[0]
                        mean = st[1] / w if w > 0.0 else 0.0
                        var = (max(st[2] / w - mean * mean, 0.0) if w >= OFFSET_MIN_WEIGHT
                               else cv_extra)
                        z = zf * (1.0 + mean)
                        used[k] = True
                        if w < OFFSET_MIN_WEIGHT:
                            unlearned, fb_bias = True, own_bias
                        if additive:
                            r = (r or 0.0) + var * z * z
            step = load_tracker.update(z, dts[k], r, ok[k])
            meas[k] = z
            meas_std[k] = step.measurement_std
            load[k] = step.value
            # The filter takes the measurement noise as white; a road's dynamic
            # load is correlated from one revolution to the next (1-15 Hz against
            # 8-14 revolutions a second), and then the mean of n revolutions is
            # worth fewer. With lag-1 correlation φ of the innovations and gain K,
            # the variance of the smoothed value grows by (1 + a)/(1 - a), a =
            # φ(1 - K) (an exponential smoother of AR(1) noise).
            e = step.innovation
            if ok[k] and not step.gated and e == e:
                if e_prev == e_prev:
                    sxx = rho * sxx + e_prev * e_prev
                    sxy = rho * sxy + e * e_prev
                e_prev = e
            elif not ok[k]:
                e_prev = math.nan
            phi = min(max(sxy / sxx, 0.0), MAX_CORRELATION) if sxx > 0.0 else 0.0
            r_now = step.measurement_std**2
            gain = min(step.std**2 / r_now, 1.0) if r_now > 0.0 else 1.0
            a = phi * (1.0 - gain)
            inflate = (1.0 + a) / (1.0 - a)
            if ok[k] and not step.gated and z == z:
                fb_share = (1.0 - gain) * fb_share + (gain if unlearned else 0.0)
            b = (1.0 - fb_share) * bias + fb_share * fb_bias if fb_share > 0.0 else bias
            load_std[k] = math.sqrt(step.std**2 * inflate + (b * step.value) ** 2)
            p_std = self._pressure_std
            if p_std > 0.0 and p_sens == p_sens:
                load_std[k] = math.sqrt(step.std**2 * inflate + (b * step.value) ** 2
                                        + (p_sens * p_std * step.value) ** 2)
            gated[k] = step.gated
            if use_tread:
                known = step.value == step.value
                zt = ta[k] + tb[k] * step.value if known else math.nan
                rt = tr[k] if tr[k] == tr[k] and tr[k] > 0 else None
                ts = tread_tracker.update(zt, dts[k], rt,
                                          ok[k] and known and not step.gated and not used[k])
                # Nothing before the first measurement: a start value is not an estimate.
                tread[k], tread_std[k] = ts.value, ts.std
                t_bias = self.model.tracking.tread_bias
                if t_bias > 0.0:
                    tread_std[k] = math.sqrt(ts.std * ts.std + t_bias * t_bias)
        self._corr = [sxx, sxy, e_prev]
        self._fallback_bias = [fb_share, fb_bias]
        self._pressure_sensitivity = p_sens
        self.n_outliers += int(gated.sum())
        return {"columns": cols, "gated": gated, "fallback": used}
