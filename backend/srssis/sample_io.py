"""A sample frame on disk: what `srssis render` writes and what the still-frame path reads."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from PIL import Image

from . import codec
from .camera import Camera
from .display import srgb8, to_display
from .sampler import Sample
from .variant import mitsuba


def write_exr(path: Path, array: np.ndarray) -> None:
    mi = mitsuba()
    a = np.ascontiguousarray(array, np.float32)
    mi.Bitmap(a if a.ndim == 3 else a[..., None]).write(str(path))


def read_exr(path: Path) -> np.ndarray:
    mi = mitsuba()
    return np.array(mi.Bitmap(str(path)), dtype=np.float32)


def encode_sample(sample: Sample) -> tuple[np.ndarray, codec.Mapping]:
    """The 8-bit RGB frame exactly as it is streamed, and the mapping that decodes it."""
    mapping = codec.mapping_for(codec.adaptive_imax(sample.irradiance, sample.valid))
    return codec.encode(sample.irradiance, mapping), mapping


def sample_meta(sample: Sample, mapping: codec.Mapping, scene: str) -> dict:
    irr = sample.irradiance[sample.valid]
    return {
        "scene": scene,
        "camera": sample.camera.model_dump(),
        "width": sample.width,
        "height": sample.height,
        "spp": sample.spp,
        "seed": sample.seed,
        "passes": sample.passes,
        **mapping.as_dict(),
        "truncated_fraction": float((irr > mapping.imax).mean()) if irr.size else 0.0,
        "valid_fraction": float(sample.valid.mean()),
        "render_ms": round(sample.render_ms, 2),
        "variant": sample.variant,
    }


def write_sample(out: Path, sample: Sample, scene: str) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    encoded, mapping = encode_sample(sample)
    write_exr(out / "radiance.exr", sample.radiance)
    Image.fromarray(to_display(sample.radiance)).save(out / "radiance.png")
    write_exr(out / "irradiance.exr", sample.irradiance)
    Image.fromarray(encoded).save(out / "encoded.png")
    Image.fromarray(srgb8(sample.albedo)).save(out / "albedo.png")
    write_exr(out / "depth.exr", sample.depth)
    write_exr(out / "normal.exr", sample.normal)
    meta = sample_meta(sample, mapping, scene)
    (out / "meta.json").write_text(json.dumps(meta, indent=2))
    return meta


def read_encoded(out: Path) -> tuple[np.ndarray, dict, Camera]:
    meta = json.loads((out / "meta.json").read_text())
    return np.asarray(Image.open(out / "encoded.png").convert("RGB")), meta, Camera(**meta["camera"])
