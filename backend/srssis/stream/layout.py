"""How a streamed irradiance frame's channels sit in the video picture (shared/constants.json
`stream.layout`).

- "planar": the three channels side by side as grey tiles, [R | G | B], each the sample's size.
  H.264 and VP8 as browsers decode them keep one chroma sample per 2×2 pixels (4:2:0); irradiance
  changes colour across geometric edges (a red wall's light on a white floor), and there 4:2:0 cost
  cornell's final image 3.4–3.9 dB at ×2 (256–2048 spp samples) and 2.2 dB denoised at 16 spp.
  As grey tiles every channel is luma, kept at full resolution: per byte, far closer to what went in.
- "rgb": the channels as the picture's colour (what a PNG still sample still is).

The client un-tiles in web/shaders/decode.frag.glsl; `from_video` is its NumPy twin.
"""

from __future__ import annotations

import numpy as np

from srssis import conventions

PLANAR, RGB = "planar", "rgb"


def settings() -> dict:
    return conventions.constants()["stream"]


def stream_layout() -> str:
    """The layout live sessions (and the bench's streams) send irradiance in."""
    return settings()["layout"]


def stream_crf() -> int:
    """x264's constant-rate factor for irradiance in that layout (radiance keeps the encoder's)."""
    return int(settings()["irradiance_crf"][stream_layout()])


def _planar(layout: str) -> bool:
    if layout not in (PLANAR, RGB):
        raise ValueError(f"unknown layout {layout!r}")
    return layout == PLANAR


def to_video(rgb: np.ndarray, layout: str) -> np.ndarray:
    """The 8-bit picture that goes into the video encoder for an 8-bit RGB irradiance image."""
    if not _planar(layout):
        return rgb
    return np.concatenate([np.repeat(rgb[..., c : c + 1], 3, axis=-1) for c in range(3)], axis=1)


def from_video(picture: np.ndarray, width: int, height: int, layout: str) -> np.ndarray:
    """The RGB irradiance image (height × width × 3, 8-bit) back from a decoded picture whose
    top-left holds it (NumPy twin of decode.frag.glsl's fetch): a planar tile's green channel."""
    if not _planar(layout):
        return picture[:height, :width].copy()
    return np.stack([picture[:height, c * width : (c + 1) * width, 1] for c in range(3)], axis=-1)
