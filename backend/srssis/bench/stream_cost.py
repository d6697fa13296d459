"""Bandwidth (the paper's Table 4) and server cost (Table 5): the irradiance stream at each
magnification against the native-resolution radiance stream, through the same encoder and
settings, over a scene's camera path; and the milliseconds each sample frame took to render."""

from __future__ import annotations

import math

import numpy as np

from srssis.stream.display import to_display
from srssis.stream.sample_io import encode_sample
from srssis.render.sampler import Sampler
from srssis.bench.rows import (IRRADIANCE_STREAM, NATIVE_STREAM, SERVER_NATIVE, SERVER_SAMPLE, BandwidthRow,
                               ServerRow)
from srssis.bench.video import transmit


UNCAPPED_BPS = 1_000_000_000  # constant quality alone: a session's cap would clip the streams it compares


def _stream(images: list[np.ndarray], fps: float, codec: str) -> float:
    """Bytes per second of these frames encoded as one stream at fps, at the live encoder's constant
    quality without its bitrate cap."""
    return transmit(images, fps, codec, decode=False, bitrate=UNCAPPED_BPS).bytes_per_s


def measure(sampler: Sampler, cameras, width: int, height: int, scales, spp: int, fps: float = 30.0,
            interpolated: int = 3, codec: str = "h264", progress=None) -> tuple[list[BandwidthRow], list[ServerRow]]:
    """(bandwidth rows, server rows). With interpolation the client shows `interpolated` frames
    between samples, so one display frame in interpolated + 1 is sampled."""
    bandwidth: list[BandwidthRow] = []
    server: list[ServerRow] = []
    every = interpolated + 1
    native = [sampler.render(c, width, height, spp, seed=k) for k, c in enumerate(cameras)]
    native_ms = float(np.median([s.render_ms for s in native]))
    native_bps = _stream([to_display(s.radiance) for s in native], fps, codec)
    bandwidth.append(BandwidthRow(method=NATIVE_STREAM, scale=1, interpolation=False, bytes_per_s=native_bps,
                                  ratio_to_native=1.0))
    server.append(ServerRow(method=SERVER_NATIVE, scale=1, width=width, height=height, spp=spp, ms_per_frame=native_ms,
                            ratio_to_native=1.0))
    for scale in scales:
        w, h = max(1, math.ceil(width / scale)), max(1, math.ceil(height / scale))
        samples = [sampler.render(c.with_aspect(w / h), w, h, spp, seed=k) for k, c in enumerate(cameras)]
        encoded = [encode_sample(s)[0] for s in samples]
        for interp, frames, rate in ((False, encoded, fps), (True, encoded[::every], fps / every)):
            bps = _stream(frames, rate, codec)
            bandwidth.append(BandwidthRow(method=IRRADIANCE_STREAM, scale=scale, interpolation=interp, bytes_per_s=bps,
                                          ratio_to_native=bps / native_bps))
        ms = float(np.median([s.render_ms for s in samples]))
        server.append(ServerRow(method=SERVER_SAMPLE, scale=scale, width=w, height=h, spp=spp, ms_per_frame=ms,
                                ratio_to_native=ms / native_ms))
        if progress:
            progress(scale)
    return bandwidth, server
