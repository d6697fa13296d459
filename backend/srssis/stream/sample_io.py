"""A sample frame on disk: what `srssis render` writes and what the still-frame path reads."""

from __future__ import annotations

import io
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image

from srssis.stream import codec
from srssis.camera import Camera
from srssis.stream.display import srgb8, to_display
from srssis.render.sampler import Sample
from srssis.render.variant import mitsuba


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


def mean_irradiance(sample: Sample) -> list[float]:
    """The mean irradiance (RGB) over the sample's valid pixels; 0 where none is valid."""
    irr = sample.irradiance[sample.valid]
    return [float(v) for v in irr.mean(0, dtype=np.float64)] if irr.size else [0.0, 0.0, 0.0]


def sample_meta(sample: Sample, mapping: codec.Mapping, scene: str) -> dict:
    irr = sample.irradiance[sample.valid]
    return {
        "scene": scene,
        "camera": sample.camera.model_dump(),
        "width": sample.width,
        "height": sample.height,
        "spp": sample.spp,
        "seed": sample.seed,
        "max_depth": sample.max_depth,
        "passes": sample.passes,
        **mapping.as_dict(),
        "truncated_fraction": float((irr > mapping.imax).mean()) if irr.size else 0.0,
        "valid_fraction": float(sample.valid.mean()),
        "mean_irradiance": mean_irradiance(sample),
        "render_ms": round(sample.render_ms, 2),
        "variant": sample.variant,
        "denoise": sample.denoiser,  # srssis.render.denoise: what cleaned the irradiance
        "denoise_ms": round(sample.denoise_ms, 2),  # 0 where it is off
        "history_spp": round(sample.history_spp, 2),  # mean paths per valid pixel behind it, accumulated history included
        "sun": sample.sun,  # srssis.render.sun: "client", the directional lights' direct light is the client's to add
    }


def png_bytes(image: np.ndarray) -> bytes:
    """An 8-bit image as PNG file bytes (the one PNG encoder of streamed and written frames)."""
    buffer = io.BytesIO()
    Image.fromarray(image).save(buffer, format="PNG")
    return buffer.getvalue()


@dataclass(frozen=True)
class EncodedFrame:
    """A sample as it leaves the server: the 8-bit mapped irradiance as PNG, and its metadata."""

    png: bytes  # encoded.png, byte for byte
    meta: dict  # meta.json

    @property
    def mapping(self) -> codec.Mapping:
        return codec.Mapping(imax=self.meta["imax"], a=self.meta["a"], b=self.meta["b"])


def encode_frame(sample: Sample, scene: str) -> EncodedFrame:
    """encoded.png and meta.json of a sample: `srssis render` and POST /api/sample both use this."""
    encoded, mapping = encode_sample(sample)
    return EncodedFrame(png=png_bytes(encoded), meta=sample_meta(sample, mapping, scene))


def write_sample(out: Path, sample: Sample, scene: str) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    frame = encode_frame(sample, scene)
    write_exr(out / "radiance.exr", sample.radiance)
    Image.fromarray(to_display(sample.radiance)).save(out / "radiance.png")
    write_exr(out / "irradiance.exr", sample.irradiance)
    (out / "encoded.png").write_bytes(frame.png)
    Image.fromarray(srgb8(sample.albedo)).save(out / "albedo.png")
    write_exr(out / "depth.exr", sample.depth)
    write_exr(out / "normal.exr", sample.normal)
    (out / "meta.json").write_text(json.dumps(frame.meta, indent=2))
    return frame.meta


def read_encoded(out: Path) -> tuple[np.ndarray, dict, Camera]:
    meta = json.loads((out / "meta.json").read_text())
    return np.asarray(Image.open(out / "encoded.png").convert("RGB")), meta, Camera(**meta["camera"])
