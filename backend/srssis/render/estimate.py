"""Eq. 4, I = (L − Le) / albedo: a sample's screen-space irradiance from its radiance, emission
and albedo, with where the ratio is undefined made explicit."""

from __future__ import annotations

import numpy as np

from srssis import conventions


def estimate_irradiance(radiance, emission, albedo, hit):
    """eq. 4, I = (L − Le) / albedo per channel, with where it is undefined made explicit.

    A channel whose albedo is ≈ 0 takes the mean of the pixel's defined channels; a pixel that hit
    geometry but has no defined channel takes the mean of its defined neighbours; a pixel whose
    ray missed is 0 and invalid. Returns (irradiance float32 HxWx3, valid bool HxW), never NaN.
    """
    eps = conventions.constants()["irradiance"]["albedo_epsilon"]
    defined = albedo > eps
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(defined, np.maximum(radiance - emission, 0) / np.where(defined, albedo, 1), 0)
    count = defined.sum(-1, keepdims=True)
    mean = ratio.sum(-1, keepdims=True) / np.maximum(count, 1)
    irr = np.where(defined, ratio, mean)
    valid = count[..., 0] > 0
    irr = fill_from_neighbours(irr, valid, hit & ~valid)
    valid = valid | (hit & (irr.sum(-1) > 0))
    irr[~valid] = 0
    return np.nan_to_num(irr, nan=0.0, posinf=0.0, neginf=0.0).astype(np.float32), valid


def fill_from_neighbours(irr, valid, holes, iterations: int = 8):
    """irr with each hole pixel set to the mean of its known 3×3 neighbours, growing inward for
    up to `iterations` rings (the holes no known pixel reaches stay as they were)."""
    if not holes.any():
        return irr
    irr, known = irr.copy(), valid.copy()
    for _ in range(iterations):
        todo = holes & ~known
        if not todo.any():
            break
        w = np.pad(known.astype(np.float32), 1)
        v = np.pad(irr * known[..., None], ((1, 1), (1, 1), (0, 0)))
        h, wd = known.shape
        wsum = sum(w[dy : dy + h, dx : dx + wd] for dy in range(3) for dx in range(3))
        vsum = sum(v[dy : dy + h, dx : dx + wd] for dy in range(3) for dx in range(3))
        fill = todo & (wsum > 0)
        irr[fill] = vsum[fill] / wsum[fill][:, None]
        known = known | fill
    return irr


__all__ = ["estimate_irradiance", "fill_from_neighbours"]
