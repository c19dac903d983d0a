"""Time signals that drive joints and scale loads.

A signal is called with a time in s and returns ``(value, first derivative, second
derivative)``. A prescribed joint needs all three (the integrator imposes angle, velocity and
acceleration exactly); an applied torque or a load factor uses only the value.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from flexdyn.errors import ModelError


class Signal:
    """Base class: ``signal(t) -> (f, df/dt, d2f/dt2)``."""

    def __call__(self, t: float) -> tuple[float, float, float]:  # pragma: no cover - abstract
        raise NotImplementedError


@dataclass(frozen=True, slots=True, kw_only=True)
class Constant(Signal):
    """A constant ``value`` (any unit)."""

    value: float

    def __call__(self, t: float) -> tuple[float, float, float]:
        return (self.value, 0.0, 0.0)


@dataclass(frozen=True, slots=True, kw_only=True)
class Sine(Signal):
    """``offset + amplitude * sin(omega t + phase)``; omega in rad/s, phase in rad."""

    amplitude: float
    omega: float
    phase: float = 0.0
    offset: float = 0.0

    def __post_init__(self) -> None:
        for key in ("amplitude", "omega", "phase", "offset"):
            v = getattr(self, key)
            if not math.isfinite(v):
                raise ModelError(f"sine signal: {key} = {v!r} must be finite")

    def __call__(self, t: float) -> tuple[float, float, float]:
        a, w = self.amplitude, self.omega
        arg = w * t + self.phase
        return (self.offset + a * math.sin(arg), a * w * math.cos(arg), -a * w * w * math.sin(arg))


@dataclass(frozen=True, slots=True, kw_only=True)
class Polynomial(Signal):
    """``sum_k coefficients[k] * t**k`` for ``t <= hold_after`` (s), then held at its end value.

    With ``hold_after = None`` the polynomial runs for ever. Holding makes velocity and
    acceleration zero after ``hold_after`` (a cubic with zero end velocity, as in seed 001's joint
    laws, then has a jump of acceleration only).
    """

    coefficients: tuple[float, ...]
    hold_after: float | None = None

    def __post_init__(self) -> None:
        if not self.coefficients:
            raise ModelError("polynomial signal: coefficients must not be empty")
        if any(not math.isfinite(c) for c in self.coefficients):
            raise ModelError(f"polynomial signal: coefficients {self.coefficients!r} must be finite")
        if self.hold_after is not None and not (math.isfinite(self.hold_after) and self.hold_after >= 0):
            raise ModelError(f"polynomial signal: hold_after = {self.hold_after!r} s must be non-negative")

    def __call__(self, t: float) -> tuple[float, float, float]:
        hold = self.hold_after is not None and t > self.hold_after
        tt = self.hold_after if hold and self.hold_after is not None else t
        f = df = ddf = 0.0
        for k, c in enumerate(self.coefficients):
            f += c * tt**k
            if k >= 1:
                df += k * c * tt ** (k - 1)
            if k >= 2:
                ddf += k * (k - 1) * c * tt ** (k - 2)
        if hold:
            return (f, 0.0, 0.0)
        return (f, df, ddf)


@dataclass(frozen=True, slots=True, kw_only=True)
class SpinUp(Signal):
    """Simo & Vu-Quoc's spin-up angle, rad: a smooth ramp to ``omega_final`` (rad/s) in ``ramp_time`` (s).

    theta(t) = (w/T) [t^2/2 + (T/(2 pi))^2 (cos(2 pi t/T) - 1)] for t <= T, then w t - w T/2.
    """

    omega_final: float = 6.0
    ramp_time: float = 15.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.ramp_time) and self.ramp_time > 0):
            raise ModelError(f"spin-up signal: ramp_time = {self.ramp_time!r} s must be positive")
        if not math.isfinite(self.omega_final):
            raise ModelError(f"spin-up signal: omega_final = {self.omega_final!r} rad/s must be finite")

    def __call__(self, t: float) -> tuple[float, float, float]:
        w, T = self.omega_final, self.ramp_time
        if t <= T:
            k = 2.0 * math.pi / T
            f = (w / T) * (t * t / 2.0 + (math.cos(k * t) - 1.0) / (k * k))
            df = (w / T) * (t - math.sin(k * t) / k)
            ddf = (w / T) * (1.0 - math.cos(k * t))
            return (f, df, ddf)
        return (w * t - w * T / 2.0, w, 0.0)


@dataclass(frozen=True, slots=True, kw_only=True)
class FunctionSignal(Signal):
    """A signal from Python callables (value, and optionally its first two derivatives).

    Derivatives not given are taken as zero; give them for a prescribed joint.
    """

    value: Callable[[float], float]
    derivative: Callable[[float], float] | None = None
    second_derivative: Callable[[float], float] | None = None

    def __call__(self, t: float) -> tuple[float, float, float]:
        d1 = self.derivative(t) if self.derivative is not None else 0.0
        d2 = self.second_derivative(t) if self.second_derivative is not None else 0.0
        return (float(self.value(t)), float(d1), float(d2))
