"""Denoising a sample's irradiance on the server, after the estimate (and the accumulation) and
before the 8-bit mapping: Intel Open Image Denoise through `pyoidn`, its CPU device (its CUDA
device where Mitsuba runs the `cuda` variant).

OIDN's "RT" filter on the irradiance alone (HDR). Measured on cornell and room at 128² against
1024 spp (shared/FACTS.md): white albedo + the sample's normals as auxiliary images, or the
first-hit albedo + normals, scored 0.2–0.7 dB *below* colour alone, and the "RTLightmap" filter
0.1–0.9 dB below; so no auxiliary images. Invalid pixels (rays that missed) are filled from
their nearest valid neighbour before the filter (a black background would bleed into the surfaces' edges)
and are zero and invalid after it. The result is faded back to the raw estimate by paths per
pixel (shared/constants.json `denoise`), so a converged sample keeps what it has.
"""

from __future__ import annotations

import threading
import time

import numpy as np

from srssis import SrssisError, conventions

OIDN, OFF = "oidn", "off"
_LOCK = threading.Lock()  # pyoidn serialises its shared filter anyway; this keeps its first set-up single


def settings() -> dict:
    return conventions.constants()["denoise"]


def methods() -> tuple[str, ...]:
    return tuple(settings()["methods"])


def check_method(method: str) -> str:
    if method not in methods():
        raise SrssisError(f"denoise must be one of {', '.join(methods())}, not {method!r}")
    return method


def fade_weight(spp) -> np.ndarray:
    """How much of OIDN's result to keep at `spp` paths per pixel (scalar or per pixel): 1 up to
    fade_start_spp, 0 from fade_end_spp, linear in log2(spp) between."""
    s = settings()
    lo, hi = np.log2(s["fade_start_spp"]), np.log2(s["fade_end_spp"])
    x = np.log2(np.maximum(np.asarray(spp, dtype=np.float64), 1.0))
    return np.clip((hi - x) / (hi - lo), 0.0, 1.0).astype(np.float32)


def _filled(irradiance: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """The irradiance with every invalid pixel given its nearest valid pixel's value: one distance
    transform, where growing rings inward took 240 ms at 150² under a sky (one pass per ring)."""
    from scipy import ndimage

    if valid.all() or not valid.any():
        return irradiance
    rows, cols = ndimage.distance_transform_edt(~valid, return_distances=False, return_indices=True)
    return irradiance[rows, cols]


def _device() -> str:
    from srssis.render.variant import select_variant

    return "cuda" if select_variant().startswith("cuda") else "cpu"


def _oidn(color: np.ndarray) -> np.ndarray:
    import pyoidn

    if _device() == "cuda":  # pragma: no cover - no GPU here
        try:
            import torch  # pyoidn runs OIDN's CUDA device on CUDA tensors
        except ImportError:
            torch = None
        if torch is not None:
            return pyoidn.denoise(torch.from_numpy(color).cuda(), hdr=True, quality=settings()["quality"]).cpu().numpy()
    with _LOCK:
        return pyoidn.denoise(color, hdr=True, quality=settings()["quality"])


def denoise(irradiance: np.ndarray, valid: np.ndarray, spp) -> tuple[np.ndarray, float]:
    """(denoised irradiance float32 HxWx3, milliseconds it took). `spp`: paths per pixel behind
    each pixel (a number, or HxW with an accumulated history's lengths), for the fade. Invalid
    pixels are 0 in the result; no NaN or inf."""
    t0 = time.perf_counter()
    weight = fade_weight(spp)
    if not valid.any() or not np.any(weight > 0):
        return irradiance.astype(np.float32, copy=True), 1000 * (time.perf_counter() - t0)
    color = np.ascontiguousarray(_filled(np.maximum(irradiance, 0), valid), dtype=np.float32)
    clean = np.maximum(np.nan_to_num(_oidn(color), nan=0.0, posinf=0.0, neginf=0.0), 0)
    w = weight[..., None] if np.ndim(weight) == 2 else weight
    out = (w * clean + (1 - w) * irradiance).astype(np.float32)
    out[~valid] = 0
    return out, 1000 * (time.perf_counter() - t0)
