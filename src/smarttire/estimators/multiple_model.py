"""A tracker whose bandwidth the data choose: interacting multiple models.

A fixed process noise is a fixed bandwidth, and no one bandwidth suits every
drive: on a straight road the quasi-static load hardly moves and a long
average is best; in a slalom or at a load step it moves within a second and
any long average lags. :class:`MultipleModelTracker` runs a bank of random
walks at bandwidths spread over two and a half decades (the model file's
``process_noises``) and mixes them by how well each predicted the recent
measurements: the interacting multiple-model (IMM) filter of Blom and
Bar-Shalom [1]_. Nothing in it is fitted to a road: the bank spans from a
wheel whose load is constant to one whose load changes by tens of percent
within a second, and the data pick.

* **Models.** Model ``j`` is ``x_k = x_{k-1} + w``, ``var w = q_j·dt``. Between
  revolutions the modes switch as a Markov chain with rate ``switch_rate``
  [1/s] (a switch probability ``1 - exp(-rate·dt)``, shared equally among the
  other models), and the IMM mixes the states before each prediction.
* **Measurement noise from differences** [2]_. The variance ``R`` is learned from
  the measurements themselves, not from the filter's innovations (which
  confound ``R`` with the process noise of whichever model is used): the
  second difference ``d = z_k - 2 z_{k-1} + z_{k-2}`` of a random walk seen
  through white noise has ``E d² ≈ R_k + 4 R_{k-1} + R_{k-2}`` when the walk
  moves little between three revolutions (Gasser, Sroka and
  Jennen-Steinmetz's estimator, exponentially forgotten with
  ``noise_forgetting``). The noise is ``R_k = λ + r_k``: ``r_k`` the
  estimator's own variance of the revolution when it has one (0 else), ``λ``
  what the data add to it (a road's dynamic load, above all), learned as
  ``(d² - r_k - 4 r_{k-1} - r_{k-2}) / 6``. Each ``d²`` is winsorised at
  :data:`DIFFERENCE_CAP` times its expected value, so a step or an outlier
  moves ``R`` little. The calibration's prior ``measurement_noise`` (without
  one, and with own variances, the prior is ``λ = 0``: they are right) counts
  as ``noise_weight`` terms and is forgotten as the drive goes on; with
  neither, the first measurements' differences start it.
* **Start.** The first :data:`START_MEASUREMENTS` valid measurements are
  reported as their running mean and start every model at their mean. A revolution may come
  without ``r`` when others have one: its ``r`` is 0.
* **Outliers** are refused by a χ² gate on the mixture's innovation, ``ν² >
  gate²·S``, ``S`` the mixture's predicted variance plus ``R``: the state stays
  as predicted. :data:`~smarttire.estimators.tracking.GATED_RUN` refusals in a
  row on one side that agree with one another are a step larger than the
  gate: every model restarts from their mean with variance ``R/n``, and the
  revolution is marked ``step``. When refusals are sustained on both sides
  (``R`` too small for these data: a rig's prior on a rough road), the
  refused measurements enter the noise estimate, winsorised, so ``R`` grows
  until they pass.
* **Bounds.** Each model's value is clipped to ``[lower, upper]``.

The reported ``std`` is the mixture's: ``√(Σ μ_j (P_j + (x_j - x̄)²))``.

References
----------
.. [1] H. A. P. Blom, Y. Bar-Shalom, "The interacting multiple model algorithm
   for systems with Markovian switching coefficients", *IEEE Trans. Automatic
   Control* 33(8):780–783, 1988, doi:10.1109/9.1299.
.. [2] T. Gasser, L. Sroka, C. Jennen-Steinmetz, "Residual variance and
   residual pattern in nonlinear regression", *Biometrika* 73(3):625–633, 1986,
   doi:10.1093/biomet/73.3.625.

Examples
--------
A constant load, then a 20 % step: the tracker smooths the first stretch far
more than a single fast random walk would, and follows the step:

>>> import numpy as np
>>> from smarttire.estimators.tracking import TrackerSettings
>>> rng = np.random.default_rng(0)
>>> truth = np.where(np.arange(400) < 200, 5000.0, 6000.0)
>>> z = truth + 100.0 * rng.standard_normal(400)
>>> s = TrackerSettings(process_noise=0.0, measurement_noise=100.0**2,
...                     process_noises=(5.0**2, 30.0**2, 170.0**2, 1000.0**2))
>>> out = MultipleModelTracker(s).run(z, dt=0.1)
>>> bool(np.std(out.value[100:200] - 5000.0) < 30.0)
True
>>> bool(np.all(np.abs(out.value[206:] - 6000.0) < 300.0))
True
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from smarttire.estimators.tracking import (
    GATED_RUN,
    KalmanTracker,
    TrackerBase,
    TrackerSettings,
    TrackerStep,
)

__all__ = ["DIFFERENCE_CAP", "START_MEASUREMENTS", "MultipleModelTracker", "make_tracker"]

#: A second difference's square is winsorised at this multiple of its expected
#: value (3σ: a bias below 1 % on Gaussian noise, a bounded pull from a step).
#: The expected value is read off the median of the latest
#: :data:`DIFFERENCE_MEDIAN` squares (the median of χ²₁ is 0.455 of its mean),
#: not off the current estimate: a prior far too small (a rig's, on a rough
#: road) would otherwise hold the estimate down for hundreds of revolutions.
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
_RECENT_GAIN = 1.0 - _RECENT
_NAN = math.nan
_INF = math.inf
_TINY = 1e-300
#: A measurement larger in magnitude is none (predict only): the squares of
#: the differences the step takes stay finite (the runner's absurd limit,
#: ``smarttire.estimators.runner.ABSURD_MAGNITUDE``, is far below).
_LARGEST = 1e150
#: A second difference's cap over the median of the latest squares.
_CAP_SCALE = DIFFERENCE_CAP / _MEDIAN_CHI2_1

_STATE_KEYS = (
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
        self._bounded = self._lo > -math.inf or self._hi < math.inf
        self._mix_dt = _NAN
        self._mix = (_NAN, _NAN, _NAN)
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
        state = self._state(_STATE_KEYS)
        state["kind"] = "multiple_model"
        state["models"] = self._m
        return state

    def set_state(self, state: Mapping[str, Any]) -> MultipleModelTracker:
        """Restore :meth:`get_state` (of a tracker with the same settings)."""
        missing = [key for key in (*_STATE_KEYS, "models") if key not in state]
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
            capped = d2
            if cap and len(recent) == DIFFERENCE_MEDIAN:
                limit = _CAP_SCALE * sorted(recent)[DIFFERENCE_MEDIAN // 2]
                if limit < d2:  # min(d2, limit)
                    capped = limit
            recent.append(d2)
            if len(recent) > DIFFERENCE_MEDIAN:
                del recent[0]
            rho = self._rho
            self._lam_sum = rho * self._lam_sum + (capped - own) / 6.0
            self._lam_weight = rho * self._lam_weight + 1.0
            hist[0] = hist[1]
            hist[1] = [z, r]
        else:
            hist.append([z, r])

    def _mixing(self, dt: float) -> tuple[float, float, float]:
        """The Markov chain's ``stay``, ``move`` and ``stay - move`` over ``dt``
        (kept while ``dt`` repeats)."""
        switch = 1.0 - math.exp(-self._switch * dt)
        stay, move = 1.0 - switch, switch / (self._m - 1)
        self._mix_dt = dt
        self._mix = (stay, move, stay - move)
        return self._mix

    def _start(self, value: float, variance: float) -> None:
        m = self._m
        self._x = [self._bound(value)] * m
        self._p = [variance] * m
        self._mu = [1.0 / m] * m

    # The revolution's step is written out in one function with the state in
    # local variables (it runs twice per revolution: the load and the contact
    # length, where the calls and look-ups of small methods would cost more
    # than the arithmetic): mixing and prediction, the gate, each model's
    # Kalman update, the modes' likelihoods and the output; in :meth:`_update`
    # itself with the models unrolled, for a bank of four (calibrate's). The
    # bookkeeping that is not per model (the mixing matrix, R, the gate's
    # statistics, the noise learning) goes through the methods the other
    # paths use. Every
    # sum is accumulated from 0.0 in the models' order (as ``sum`` does), and
    # every ``max``/``min`` is written with the builtins' comparison (the first
    # argument kept unless the second is larger, or smaller), so that the
    # numbers are bit for bit those of the step-by-step code, NaN included.
    #
    # Mixing and prediction take O(m) per model instead of O(m²). With the
    # Markov matrix ``stay`` on the diagonal and ``move`` elsewhere, model j's
    # mixing weights are ``a·μ_i`` (i ≠ j) and ``b·μ_j``, with ``c_j =
    # (move·Σμ + (stay − move)·μ_j)/Σμ``, ``a = move/(Σμ·c_j)`` and ``b =
    # stay/(Σμ·c_j)``; so the mixed mean and variance need only the sums
    # ``Σ μ_i·x_i`` and ``Σ μ_i·(p_i + x_i²)`` (taken about the mixture's
    # mean, so nothing large cancels).

    def _update(self, z: float, dt: float, r: float | None,
                valid: bool) -> tuple[float, float, float, float, bool, bool]:
        own = 0.0
        if r is not None:
            own = float(r)
            if not 0.0 < own < _INF:  # > 0 and finite
                valid = False
        measured = valid and -_LARGEST < z < _LARGEST
        if measured and not self._noise_started:
            self._start_noise(r is not None)
        if self._x[0] != self._x[0]:
            return self._before_start(z, own, measured)
        if self._m != 4:
            return self._step(z, dt, own, measured)
        # _step for four models, unrolled.
        x0, x1, x2, x3 = self._x
        m0, m1, m2, m3 = self._mu
        p0, p1, p2, p3 = self._p
        bounded, tiny = self._bounded, _TINY
        if bounded:
            lo, hi = self._lo, self._hi
        stay, move, stay_move = self._mix if dt == self._mix_dt else self._mixing(dt)
        q0, q1, q2, q3 = self._q
        total = 0.0 + m0 + m1 + m2 + m3
        centre = (0.0 + m0 * x0 + m1 * x1 + m2 * x2 + m3 * x3) / total
        d0, d1, d2, d3 = x0 - centre, x1 - centre, x2 - centre, x3 - centre
        s1 = 0.0 + m0 * d0 + m1 * d1 + m2 * d2 + m3 * d3
        e0, e1, e2, e3 = p0 + d0 * d0, p1 + d1 * d1, p2 + d2 * d2, p3 + d3 * d3
        s2 = 0.0 + m0 * e0 + m1 * e1 + m2 * e2 + m3 * e3
        move_total = move * total

        c = (move_total + stay_move * m0) / total
        if tiny > c:  # no probability left to mix by (see _step)
            c, shift, v = tiny, 0.0, s2 / total
        else:
            tc = total * c
            a = move / tc
            b = (stay / tc - a) * m0
            shift = a * s1 + b * d0
            v = a * s2 + b * e0 - shift * shift
        m0, x0, p0 = c, centre + shift, (0.0 if 0.0 > v else v) + q0 * dt

        c = (move_total + stay_move * m1) / total
        if tiny > c:  # no probability left to mix by (see _step)
            c, shift, v = tiny, 0.0, s2 / total
        else:
            tc = total * c
            a = move / tc
            b = (stay / tc - a) * m1
            shift = a * s1 + b * d1
            v = a * s2 + b * e1 - shift * shift
        m1, x1, p1 = c, centre + shift, (0.0 if 0.0 > v else v) + q1 * dt

        c = (move_total + stay_move * m2) / total
        if tiny > c:  # no probability left to mix by (see _step)
            c, shift, v = tiny, 0.0, s2 / total
        else:
            tc = total * c
            a = move / tc
            b = (stay / tc - a) * m2
            shift = a * s1 + b * d2
            v = a * s2 + b * e2 - shift * shift
        m2, x2, p2 = c, centre + shift, (0.0 if 0.0 > v else v) + q2 * dt

        c = (move_total + stay_move * m3) / total
        if tiny > c:  # no probability left to mix by (see _step)
            c, shift, v = tiny, 0.0, s2 / total
        else:
            tc = total * c
            a = move / tc
            b = (stay / tc - a) * m3
            shift = a * s1 + b * d3
            v = a * s2 + b * e3 - shift * shift
        m3, x3, p3 = c, centre + shift, (0.0 if 0.0 > v else v) + q3 * dt

        mean = 0.0 + m0 * x0 + m1 * x1 + m2 * x2 + m3 * x3
        if bounded:
            mean = lo if lo > mean else mean
            mean = hi if hi < mean else mean
        var = (0.0 + m0 * (p0 + (x0 - mean) ** 2) + m1 * (p1 + (x1 - mean) ** 2)
               + m2 * (p2 + (x2 - mean) ** 2) + m3 * (p3 + (x3 - mean) ** 2))
        if not measured:
            self._x, self._mu, self._p = [x0, x1, x2, x3], [m0, m1, m2, m3], [p0, p1, p2, p3]
            return (mean, math.sqrt(var), self.measurement_std, _NAN, False, False)

        rr = self._r(own)
        nu = z - mean
        nis = nu * nu / (var + rr)
        gate2 = self._gate2
        gated = (nis > gate2 and (z - x0) ** 2 > gate2 * (p0 + rr)
                 and (z - x1) ** 2 > gate2 * (p1 + rr) and (z - x2) ** 2 > gate2 * (p2 + rr)
                 and (z - x3) ** 2 > gate2 * (p3 + rr))
        if gated:
            self._gate_statistics(True, nis)
            self._x, self._mu, self._p = [x0, x1, x2, x3], [m0, m1, m2, m3], [p0, p1, p2, p3]
            return self._refused(z, own, nu, rr)
        self._gate_statistics(False, nis)

        log = math.log
        s = p0 + rr
        n = z - x0
        g0 = -0.5 * (n * n / s + log(s))
        k = p0 / s
        v = x0 + k * n
        if bounded:
            v = lo if lo > v else v
            v = hi if hi < v else v
        x0 = v
        v = p0 * (1.0 - k)
        p0 = tiny if tiny > v else v

        s = p1 + rr
        n = z - x1
        g1 = -0.5 * (n * n / s + log(s))
        k = p1 / s
        v = x1 + k * n
        if bounded:
            v = lo if lo > v else v
            v = hi if hi < v else v
        x1 = v
        v = p1 * (1.0 - k)
        p1 = tiny if tiny > v else v

        s = p2 + rr
        n = z - x2
        g2 = -0.5 * (n * n / s + log(s))
        k = p2 / s
        v = x2 + k * n
        if bounded:
            v = lo if lo > v else v
            v = hi if hi < v else v
        x2 = v
        v = p2 * (1.0 - k)
        p2 = tiny if tiny > v else v

        s = p3 + rr
        n = z - x3
        g3 = -0.5 * (n * n / s + log(s))
        k = p3 / s
        v = x3 + k * n
        if bounded:
            v = lo if lo > v else v
            v = hi if hi < v else v
        x3 = v
        v = p3 * (1.0 - k)
        p3 = tiny if tiny > v else v

        exp = math.exp
        top = g0  # max(g0, g1, g2, g3)
        if g1 > top:
            top = g1
        if g2 > top:
            top = g2
        if g3 > top:
            top = g3
        m0, m1, m2, m3 = (m0 * exp(g0 - top), m1 * exp(g1 - top), m2 * exp(g2 - top),
                          m3 * exp(g3 - top))
        total = 0.0 + m0 + m1 + m2 + m3
        m0, m1, m2, m3 = m0 / total, m1 / total, m2 / total, m3 / total
        self._x, self._mu, self._p = [x0, x1, x2, x3], [m0, m1, m2, m3], [p0, p1, p2, p3]
        self._learn_noise(z, own)
        self.n_updates += 1
        mean = 0.0 + m0 * x0 + m1 * x1 + m2 * x2 + m3 * x3
        if bounded:
            mean = lo if lo > mean else mean
            mean = hi if hi < mean else mean
        var = (0.0 + m0 * (p0 + (x0 - mean) ** 2) + m1 * (p1 + (x1 - mean) ** 2)
               + m2 * (p2 + (x2 - mean) ** 2) + m3 * (p3 + (x3 - mean) ** 2))
        return (mean, math.sqrt(var), math.sqrt(rr) if rr == rr else _NAN, nu, False, False)


    def _step(self, z: float, dt: float, own: float,
              measured: bool) -> tuple[float, float, float, float, bool, bool]:
        """Mix, predict and take ``z`` (if ``measured``): any number of models."""
        m, x, mu, p = self._m, self._x, self._mu, self._p
        lo, hi, bounded = self._lo, self._hi, self._bounded
        stay, move, stay_move = self._mix if dt == self._mix_dt else self._mixing(dt)
        q = self._q
        total = sum(mu)
        sx = 0.0
        for mi, xi in zip(mu, x, strict=True):
            sx += mi * xi
        centre = sx / total
        s1 = s2 = 0.0
        for mi, xi, pi in zip(mu, x, p, strict=True):
            di = xi - centre
            s1 += mi * di
            s2 += mi * (pi + di * di)
        move_total = move * total
        sx = 0.0
        for j in range(m):
            mj = mu[j]
            dj = x[j] - centre
            c = (move_total + stay_move * mj) / total
            if _TINY > c:
                # The model's predicted probability cancelled to nothing (a
                # chain mixed through over a long dt, one model holding all the
                # probability): there are no weights to mix by, and the
                # model starts from the mixture's mean and spread.
                c, shift, pj = _TINY, 0.0, s2 / total
            else:
                tc = total * c
                a = move / tc
                own_j = (stay / tc - a) * mj
                shift = a * s1 + own_j * dj
                pj = a * s2 + own_j * (p[j] + dj * dj) - shift * shift
            xj = centre + shift
            mu[j] = c
            x[j] = xj
            p[j] = (0.0 if 0.0 > pj else pj) + q[j] * dt
            sx += c * xj
        mean = sx
        if bounded:
            mean = lo if lo > mean else mean
            mean = hi if hi < mean else mean
        var = 0.0
        for mi, pi, xi in zip(mu, p, x, strict=True):
            var += mi * (pi + (xi - mean) ** 2)
        if not measured:
            return (mean, math.sqrt(var), self.measurement_std, _NAN, False, False)

        rr = self._r(own)
        nu = z - mean
        nis = nu * nu / (var + rr)
        # An outlier is a measurement that no model finds plausible: a step
        # that the fastest model can follow is not refused.
        gate2 = self._gate2
        gated = nis > gate2 and all(
            (z - xi) ** 2 > gate2 * (pi + rr) for xi, pi in zip(x, p, strict=True))
        if self._gate_statistics(gated, nis):
            return self._refused(z, own, nu, rr)

        log, exp = math.log, math.exp
        logs = []
        for j in range(m):
            pj = p[j]
            sj = pj + rr
            nj = z - x[j]
            logs.append(-0.5 * (nj * nj / sj + log(sj)))
            k = pj / sj
            xj = x[j] + k * nj
            if bounded:
                xj = lo if lo > xj else xj
                xj = hi if hi < xj else xj
            x[j] = xj
            pj *= 1.0 - k
            p[j] = _TINY if _TINY > pj else pj
        top = max(logs)
        total = 0.0
        for j in range(m):
            w = mu[j] * exp(logs[j] - top)
            mu[j] = w
            total += w
        sx = 0.0
        for j in range(m):
            mj = mu[j] / total
            mu[j] = mj
            sx += mj * x[j]
        self._learn_noise(z, own)
        self.n_updates += 1
        mean = sx
        if bounded:
            mean = lo if lo > mean else mean
            mean = hi if hi < mean else mean
        var = 0.0
        for mi, pi, xi in zip(mu, p, x, strict=True):
            var += mi * (pi + (xi - mean) ** 2)
        return (mean, math.sqrt(var), math.sqrt(rr) if rr == rr else _NAN, nu, False, False)

    def _r(self, own: float) -> float:
        """:meth:`_noise`, kept as the latest measurement's."""
        lam_weight = self._lam_weight
        if lam_weight <= 0.0:
            rr = _NAN
        else:
            rr = self._lam_sum / lam_weight
            if 0.0 > rr:
                rr = 0.0
            rr += own
            if _TINY > rr:
                rr = _TINY
        self._last_r = rr
        return rr

    def _gate_statistics(self, gated: bool, nis: float) -> bool:
        """The forgotten counts of refusals and of ``ν²/S``; returns ``gated``."""
        g = 1.0 if gated else 0.0
        self._gate_sum = _STAT_FORGETTING * self._gate_sum + g
        self._gate_weight = _STAT_FORGETTING * self._gate_weight + 1.0
        self._recent = _RECENT * self._recent + _RECENT_GAIN * g
        if gated:
            return True
        self._run, self._run_side = [], 0
        self._nis_sum = _STAT_FORGETTING * self._nis_sum + nis
        self._nis_weight = _STAT_FORGETTING * self._nis_weight + 1.0
        return False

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
