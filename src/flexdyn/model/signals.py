"""Prescribed signals of time: value, first and second derivative.

A signal drives a cylinder length (m), a joint angle (rad) or scales an external force (1).
Every signal is a frozen dataclass with ``evaluate(t) -> (value, rate, acceleration)``, each an
array shaped like ``t`` (s). Derivatives are analytic; the tabulated signals differentiate
their interpolant exactly.

Kinds
-----
``constant``     value
``linear``       value = start + rate * t
``cubic``        value = c0 + c1 t + c2 t^2 + c3 t^3
``sine_ramp``    the seed's lifting signal: value = start + delta/2 (1 + sin(pi t / duration - pi/2))
                 for 0 <= t <= duration, held at start + delta after (and at start before 0).
                 Its rate and acceleration vanish at t = 0; the acceleration jumps at t = duration.
``table``        points (t_k, v_k) interpolated ``linear`` or ``cubic``. Beyond the first and the
                 last time the value is held constant (zero slope). The cubic spline is clamped
                 (zero end slopes), so the hold joins it with a continuous slope.
``expression``   a safe expression of t (`flexdyn.model.expression`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from flexdyn.errors import ModelError
from flexdyn.model.expression import Expression

FloatArray = NDArray[np.float64]
Jet = tuple[FloatArray, FloatArray, FloatArray]


def _times(t: FloatArray | float) -> FloatArray:
    return np.atleast_1d(np.asarray(t, dtype=float))


def _finite(name: str, **values: float) -> list[str]:
    return [f"signal '{name}': {k} = {v!r} must be a finite number" for k, v in values.items() if not math.isfinite(v)]


class Signal:
    """Base of every signal. Subclasses implement `evaluate`."""

    name: str

    def evaluate(self, t: FloatArray | float) -> Jet:  # pragma: no cover - abstract
        raise NotImplementedError

    def at(self, t: float) -> float:
        """Value at one time ``t`` (s)."""
        return float(self.evaluate(t)[0][0])


@dataclass(frozen=True, slots=True, kw_only=True)
class ConstantSignal(Signal):
    """A constant ``value`` (unit of its use)."""

    name: str
    value: float

    def __post_init__(self) -> None:
        problems = _finite(self.name, value=self.value)
        if problems:
            raise ModelError(problems)

    def evaluate(self, t: FloatArray | float) -> Jet:
        times = _times(t)
        return np.full_like(times, self.value), np.zeros_like(times), np.zeros_like(times)


@dataclass(frozen=True, slots=True, kw_only=True)
class LinearSignal(Signal):
    """``start + rate * t``: start in the unit of its use, rate in that unit per second."""

    name: str
    start: float
    rate: float

    def __post_init__(self) -> None:
        problems = _finite(self.name, start=self.start, rate=self.rate)
        if problems:
            raise ModelError(problems)

    def evaluate(self, t: FloatArray | float) -> Jet:
        times = _times(t)
        return self.start + self.rate * times, np.full_like(times, self.rate), np.zeros_like(times)


@dataclass(frozen=True, slots=True, kw_only=True)
class CubicSignal(Signal):
    """``c0 + c1 t + c2 t^2 + c3 t^3`` (coefficients in unit/s^k)."""

    name: str
    coefficients: tuple[float, float, float, float]

    def __post_init__(self) -> None:
        if len(self.coefficients) != 4:
            raise ModelError(f"signal '{self.name}': a cubic needs 4 coefficients, got {len(self.coefficients)}")
        problems = [
            f"signal '{self.name}': coefficient c{k} = {c!r} must be a finite number"
            for k, c in enumerate(self.coefficients)
            if not math.isfinite(c)
        ]
        if problems:
            raise ModelError(problems)

    def evaluate(self, t: FloatArray | float) -> Jet:
        times = _times(t)
        c0, c1, c2, c3 = self.coefficients
        value = c0 + times * (c1 + times * (c2 + times * c3))
        rate = c1 + times * (2 * c2 + 3 * c3 * times)
        return value, rate, 2 * c2 + 6 * c3 * times


@dataclass(frozen=True, slots=True, kw_only=True)
class SineRampSignal(Signal):
    """The seed's ramp (its Eq. 1 with f(t) a half sine), held after ``duration``.

    Parameters
    ----------
    start
        Value at t <= 0 (the seed's l_min), unit of its use.
    delta
        Total change (may be negative), same unit.
    duration
        Ramp time tau, s (> 0).
    """

    name: str
    start: float
    delta: float
    duration: float

    def __post_init__(self) -> None:
        problems = _finite(self.name, start=self.start, delta=self.delta, duration=self.duration)
        if not problems and self.duration <= 0:
            problems.append(f"signal '{self.name}': duration = {self.duration!r} s must be positive")
        if problems:
            raise ModelError(problems)

    def evaluate(self, t: FloatArray | float) -> Jet:
        times = _times(t)
        tau = self.duration
        inside = (times >= 0) & (times <= tau)
        phase = np.pi * np.clip(times, 0.0, tau) / tau - np.pi / 2
        value = self.start + 0.5 * self.delta * (1 + np.sin(phase))
        w = np.pi / tau
        rate = np.where(inside, 0.5 * self.delta * w * np.cos(phase), 0.0)
        accel = np.where(inside, -0.5 * self.delta * w**2 * np.sin(phase), 0.0)
        return value, rate, accel


@dataclass(frozen=True, slots=True, kw_only=True)
class TableSignal(Signal):
    """Tabulated values ``values`` at strictly increasing ``times`` (s).

    ``interpolation`` is ``"linear"`` (piecewise linear: rate piecewise constant, acceleration
    zero inside the intervals) or ``"cubic"`` (cubic spline with zero slopes at both ends,
    continuous to the second derivative inside). Outside [times[0], times[-1]] the end value is
    held with zero rate and acceleration.
    """

    name: str
    times: tuple[float, ...]
    values: tuple[float, ...]
    interpolation: str = "linear"
    _spline: object = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        problems: list[str] = []
        if self.interpolation not in ("linear", "cubic"):
            problems.append(
                f"signal '{self.name}': interpolation {self.interpolation!r} must be 'linear' or 'cubic'"
            )
        if len(self.times) != len(self.values):
            problems.append(f"signal '{self.name}': {len(self.times)} times but {len(self.values)} values")
        if len(self.times) < 2:
            problems.append(f"signal '{self.name}': a table needs at least 2 points, got {len(self.times)}")
        if any(not math.isfinite(v) for v in (*self.times, *self.values)):
            problems.append(f"signal '{self.name}': every time and value must be a finite number")
        if not problems and any(b <= a for a, b in zip(self.times, self.times[1:])):
            problems.append(f"signal '{self.name}': times {list(self.times)} s must increase strictly")
        if problems:
            raise ModelError(problems)
        if self.interpolation == "cubic":
            from scipy.interpolate import CubicSpline

            try:
                with np.errstate(all="ignore"):
                    spline = CubicSpline(np.asarray(self.times), np.asarray(self.values), bc_type="clamped")
            except ValueError:
                spline = None
            if spline is None or not np.all(np.isfinite(spline.c)):
                raise ModelError(
                    f"signal '{self.name}': the cubic spline through these points overflows; check the units of "
                    "times and values"
                )
            object.__setattr__(self, "_spline", spline)

    def evaluate(self, t: FloatArray | float) -> Jet:
        times = _times(t)
        tk = np.asarray(self.times)
        vk = np.asarray(self.values)
        inside = (times >= tk[0]) & (times <= tk[-1])
        clipped = np.clip(times, tk[0], tk[-1])
        if self._spline is not None:
            spline = self._spline
            value = spline(clipped)  # type: ignore[operator]
            rate = np.where(inside, spline(clipped, 1), 0.0)  # type: ignore[operator]
            accel = np.where(inside, spline(clipped, 2), 0.0)  # type: ignore[operator]
            return np.asarray(value, dtype=float), rate, accel
        value = np.interp(clipped, tk, vk)
        k = np.clip(np.searchsorted(tk, clipped, side="right") - 1, 0, len(tk) - 2)
        slope = (vk[k + 1] - vk[k]) / (tk[k + 1] - tk[k])
        return value, np.where(inside, slope, 0.0), np.zeros_like(times)


@dataclass(frozen=True, slots=True, kw_only=True)
class ExpressionSignal(Signal):
    """A safe expression of ``t`` (s), result in the SI unit of its use."""

    name: str
    expression: Expression

    def evaluate(self, t: FloatArray | float) -> Jet:
        return self.expression.evaluate(t)


def check_finite(signal: Signal, t: FloatArray, what: str) -> None:
    """Raise `ModelError` if ``signal`` is not finite somewhere on the time grid ``t`` (s)."""
    value, rate, accel = signal.evaluate(t)
    for label, arr in (("value", value), ("rate", rate), ("acceleration", accel)):
        bad = ~np.isfinite(arr)
        if np.any(bad):
            t_bad = float(t[np.argmax(bad)])
            raise ModelError(f"{what}: signal '{signal.name}' has a non-finite {label} at t = {t_bad:.6g} s")
