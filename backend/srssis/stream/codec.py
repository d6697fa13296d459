"""The exponential 8-bit irradiance mapping (paper eq. 9–10, in DESIGN.md's self-consistent form).

With byte value k = 255·c: I(k) = a·(b^k − 1)/255, a·ln b = 1 (slope 1 at 0) and I(255) = Imax.
Writing x = ln b: I(k) = expm1(k·x) / (255·x). Imax ≤ 1 uses the linear map I = a·c (a = Imax,
b = 1), which is what the exponential form tends to as Imax → 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from srssis import conventions


@dataclass(frozen=True)
class Mapping:
    imax: float
    a: float
    b: float

    @property
    def linear(self) -> bool:
        return self.b == 1.0

    @property
    def log_b(self) -> float:
        return math.log(self.b)

    def as_dict(self) -> dict:
        return {"imax": self.imax, "a": self.a, "b": self.b}


def _solve_log_b(imax: float) -> float:
    """x > 0 with expm1(255x) / (255x) = imax, by bisection (the left side rises monotonically)."""
    target = imax
    lo, hi = 0.0, 1.0
    while math.expm1(255 * hi) / (255 * hi) < target:
        hi *= 2
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid == 0 or math.expm1(255 * mid) / (255 * mid) < target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def mapping_for(imax: float) -> Mapping:
    if not math.isfinite(imax) or imax <= 0:
        raise ValueError(f"Imax must be a positive finite number, not {imax}")
    if imax <= 1.0:
        return Mapping(imax=float(imax), a=float(imax), b=1.0)
    x = _solve_log_b(imax)
    return Mapping(imax=float(imax), a=1.0 / x, b=math.exp(x))


def adaptive_imax(irradiance: np.ndarray, valid: np.ndarray | None = None) -> float:
    """Imax from the frame's own irradiance: the (1 − truncate_fraction) quantile of its valid
    channel values, so at most that fraction of them clamp, bounded to [imax_min, imax_max]."""
    cfg = conventions.constants()["mapping"]
    values = irradiance[valid] if valid is not None else irradiance.reshape(-1, irradiance.shape[-1])
    values = values[np.isfinite(values)]
    if values.size == 0:
        return float(cfg["imax_min"])
    q = float(np.quantile(values, 1.0 - cfg["truncate_fraction"], method="higher"))
    return float(min(max(q, cfg["imax_min"]), cfg["imax_max"]))


def encode_continuous(irradiance: np.ndarray, m: Mapping) -> np.ndarray:
    """The inverse mapping in byte units (0..255, unrounded, clamped)."""
    i = np.clip(np.nan_to_num(np.asarray(irradiance, np.float64), nan=0.0), 0.0, m.imax)
    k = 255.0 * i / m.a if m.linear else np.log1p(255.0 * i * m.log_b) / m.log_b
    return np.clip(k, 0.0, 255.0)


def encode(irradiance: np.ndarray, m: Mapping) -> np.ndarray:
    """Nearest byte in irradiance, not in byte units: the map is convex, so rounding k would
    overshoot by more than half a step just below each interval's midpoint."""
    i = np.clip(np.nan_to_num(np.asarray(irradiance, np.float64), nan=0.0), 0.0, m.imax)
    k = np.floor(encode_continuous(i, m)).clip(0, 254)
    lo, hi = _decode64(k, m), _decode64(k + 1, m)
    return (k + (i - lo > hi - i)).astype(np.uint8)


def decode(encoded: np.ndarray, m: Mapping) -> np.ndarray:
    """Bytes (uint8, or float byte values 0..255) → irradiance, float32."""
    return _decode64(encoded, m).astype(np.float32)


def _decode64(encoded, m: Mapping) -> np.ndarray:
    k = np.asarray(encoded, np.float64)
    return m.a * k / 255.0 if m.linear else np.expm1(k * m.log_b) / (255.0 * m.log_b)


def byte_step(k: np.ndarray, m: Mapping) -> np.ndarray:
    """Irradiance between byte k and byte k + 1: the mapping's local precision."""
    k = np.asarray(k, np.float64)
    return _decode64(np.minimum(k + 1, 255), m) - _decode64(k, m)
