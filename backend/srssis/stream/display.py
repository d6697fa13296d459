"""Display transform shared with the client: exposure, tone mapping, sRGB, 8 bits
(shared/constants.json "display")."""

from __future__ import annotations

import numpy as np

from srssis import conventions


def tonemap(radiance: np.ndarray) -> np.ndarray:
    """Linear radiance → display-referred linear [0, 1] (Narkowicz's ACES fit)."""
    cfg = conventions.constants()["display"]
    # a firefly of inf is as bright as can be shown, NaN shows black: never garbage bytes
    x = np.nan_to_num(np.asarray(radiance, np.float64) * cfg["exposure"], nan=0.0, posinf=1e30, neginf=0.0)
    x = np.maximum(x, 0)
    return np.clip(x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0)


def linear_to_srgb(c: np.ndarray) -> np.ndarray:
    c = np.clip(np.asarray(c, np.float64), 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1 / 2.4) - 0.055)


def to_display(radiance: np.ndarray) -> np.ndarray:
    """What the client draws for this radiance: 8-bit sRGB."""
    return np.rint(255.0 * linear_to_srgb(tonemap(radiance))).astype(np.uint8)


def srgb8(linear: np.ndarray) -> np.ndarray:
    """Linear [0, 1] values (albedo) → 8-bit sRGB, no tone mapping."""
    return np.rint(255.0 * linear_to_srgb(linear)).astype(np.uint8)
