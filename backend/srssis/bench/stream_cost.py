"""Bandwidth (the paper's Table 4) and server cost (Table 5): the irradiance stream at each
magnification against the native-resolution radiance stream, through the same encoder and
settings, over a scene's camera path; and the milliseconds each sample frame took to render.

The samples are live ones (the live spp, one seed per display frame), streamed three ways:
- raw (IRRADIANCE_STREAM): as sampled;
- denoised (IRRADIANCE_DENOISED): each sample's irradiance through the server's OIDN stage;
- denoised + accumulated, client sun (IRRADIANCE_ACCUMULATED_SUN; scenes with a sun the client
  draws): the same from samples without their sun's direct light (srssis.render.sun);
- denoised + accumulated (IRRADIANCE_ACCUMULATED): each sample accumulated onto the previous one's
  History along the path, as a live session does, then denoised (with interpolation, the chain is
  of the samples actually sent, one display frame in interpolated + 1).
Every stream is measured at the live encoder's constant quality without its cap (bytes_per_s, the
ratio to native) and with the live sessions' cap (capped_bytes_per_s; clipped where the cap cut
it below CLIPPED_BELOW of constant quality). Server time: the render, and the denoiser and the
accumulation as their own rows (ratio_to_sample: ÷ the sample's render); native's render and,
beside it, OIDN on it with albedo and normal (a denoising pixel stream's cost); and a PROBE_SIDE²
sample's render and denoiser, wherever the display size puts the magnified samples.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from srssis.bench.live import denoised_radiance
from srssis.bench.quality import denoised
from srssis.render import denoise
from srssis.render import sun as sun_modes
from srssis.render.accumulate import History, reproject
from srssis.stream.display import to_display
from srssis.stream.sample_io import encode_sample
from srssis.render.sampler import Sample, Sampler
from srssis.bench.rows import (IRRADIANCE_ACCUMULATED, IRRADIANCE_ACCUMULATED_SUN, IRRADIANCE_DENOISED, IRRADIANCE_STREAM, NATIVE_STREAM,
                               SERVER_ACCUMULATE, SERVER_DENOISE, SERVER_NATIVE, SERVER_NATIVE_DENOISE, SERVER_PROBE_DENOISE,
                               SERVER_PROBE_SAMPLE, SERVER_SAMPLE, BandwidthRow, ServerRow)
from srssis.bench.video import transmit, transmit_irradiance


UNCAPPED_BPS = 1_000_000_000  # constant quality alone: a session's cap would clip the streams it compares
CLIPPED_BELOW = 0.97  # a capped stream this much smaller than constant quality was cut by the cap
PROBE_SIDE = 150  # the sample size of the denoiser's cost goal
PROBE_RENDERS = 3
NATIVE_DENOISED_FRAMES = 5  # native frames OIDN is timed on


def _stream(send, images: list[np.ndarray], fps: float, codec: str) -> float:
    """Bytes per second of these frames sent as one stream at fps (`send`: bench.video's transmit,
    or transmit_irradiance in the stream's layout and at its CRF), at the live encoder's constant
    quality without its bitrate cap."""
    return send(images, fps, codec, decode=False, bitrate=UNCAPPED_BPS).bytes_per_s


def _capped(send, images: list[np.ndarray], fps: float, codec: str) -> float:
    """The same at the live sessions' bitrate cap (the encoder's default)."""
    return send(images, fps, codec, decode=False).bytes_per_s


def _bandwidth(method: str, scale: float, interp: bool, images, fps: float, codec: str, spp: int,
               native_bps: float | None = None) -> BandwidthRow:
    send = transmit if method == NATIVE_STREAM else transmit_irradiance
    bps, capped = _stream(send, images, fps, codec), _capped(send, images, fps, codec)
    return BandwidthRow(method=method, scale=scale, interpolation=interp, bytes_per_s=bps,
                        ratio_to_native=1.0 if native_bps is None else bps / native_bps, spp=spp,
                        capped_bytes_per_s=capped, clipped=bool(capped < CLIPPED_BELOW * bps))


def chained(samples: list[Sample]) -> tuple[list[Sample], list[float]]:
    """Each sample accumulated onto the previous one's History and denoised, as a live session
    does: (the samples, each one's reprojection + blend in ms; 0 for the first, which has none)."""
    out, ms, history = [], [], None
    for sample in samples:
        t0 = time.perf_counter()
        prior = None if history is None else reproject(history, sample.camera, sample.position, sample.normal, sample.valid)
        acc = replace(sample, prior=prior, denoiser=denoise.OIDN)
        acc.accumulated  # the blend
        ms.append(0.0 if history is None else 1000 * (time.perf_counter() - t0))
        out.append(acc.finish())
        history = History.of(acc)
    return out, ms


def _server(method: str, scale: float, width: int, height: int, spp: int, ms: float, native_ms: float,
            sample_ms: float | None = None) -> ServerRow:
    row = ServerRow(method=method, scale=scale, width=width, height=height, spp=spp, ms_per_frame=ms,
                    ratio_to_native=ms / native_ms)
    if sample_ms is not None:
        row["ratio_to_sample"] = ms / sample_ms
    return row


def probe(sampler: Sampler, camera, spp: int, native_ms: float, side: int = PROBE_SIDE) -> list[ServerRow]:
    """A side² sample's render and denoiser (medians of PROBE_RENDERS, after a warm-up render)."""
    cam = camera.with_aspect(1.0)
    sampler.render(cam, side, side, spp, seed=0)
    samples = [denoised(sampler.render(cam, side, side, spp, seed=k + 1)).finish() for k in range(PROBE_RENDERS)]
    render_ms = float(np.median([s.render_ms for s in samples]))
    denoise_ms = float(np.median([s.denoise_ms for s in samples]))
    return [_server(SERVER_PROBE_SAMPLE, math.nan, side, side, spp, render_ms, native_ms),
            _server(SERVER_PROBE_DENOISE, math.nan, side, side, spp, denoise_ms, native_ms, render_ms)]


def measure(sampler: Sampler, cameras, width: int, height: int, scales, spp: int, fps: float = 30.0,
            interpolated: int = 3, codec: str = "h264", progress=None,
            probe_side: int | None = PROBE_SIDE) -> tuple[list[BandwidthRow], list[ServerRow]]:
    """(bandwidth rows, server rows). With interpolation the client shows `interpolated` frames
    between samples, so one display frame in interpolated + 1 is sampled."""
    bandwidth: list[BandwidthRow] = []
    server: list[ServerRow] = []
    every = interpolated + 1
    pixels = sampler.texel_centred(False)  # native radiance is a pixel stream's: jittered
    native = [pixels.render(c, width, height, spp, seed=k) for k, c in enumerate(cameras)]
    native_ms = float(np.median([s.render_ms for s in native]))
    native_row = _bandwidth(NATIVE_STREAM, 1, False, [to_display(s.radiance) for s in native], fps, codec, spp)
    bandwidth.append(native_row)
    native_bps = native_row["bytes_per_s"]
    server.append(ServerRow(method=SERVER_NATIVE, scale=1, width=width, height=height, spp=spp, ms_per_frame=native_ms,
                            ratio_to_native=1.0))
    clean_ms = float(np.median([denoised_radiance(s)[1] for s in native[:NATIVE_DENOISED_FRAMES]]))
    server.append(_server(SERVER_NATIVE_DENOISE, 1, width, height, spp, clean_ms, native_ms, native_ms))
    for scale in scales:
        w, h = max(1, math.ceil(width / scale)), max(1, math.ceil(height / scale))
        samples = [sampler.render(c.with_aspect(w / h), w, h, spp, seed=k) for k, c in enumerate(cameras)]
        clean = [denoised(s).finish() for s in samples]
        chain, chain_ms = chained(samples)
        streams = {IRRADIANCE_STREAM: (samples, samples[::every]), IRRADIANCE_DENOISED: (clean, clean[::every]),
                   IRRADIANCE_ACCUMULATED: (chain, chained(samples[::every])[0])}
        if sun_modes.client_draws(sampler.scene):
            sunless = [sampler.render(c.with_aspect(w / h), w, h, spp, seed=k, sun=sun_modes.CLIENT) for k, c in enumerate(cameras)]
            streams[IRRADIANCE_ACCUMULATED_SUN] = (chained(sunless)[0], chained(sunless[::every])[0])
        for method, (each, sent) in streams.items():
            for interp, frames, rate in ((False, each, fps), (True, sent, fps / every)):
                bandwidth.append(_bandwidth(method, scale, interp, [encode_sample(s)[0] for s in frames], rate, codec, spp,
                                            native_bps))
        ms = float(np.median([s.render_ms for s in samples]))
        server.append(ServerRow(method=SERVER_SAMPLE, scale=scale, width=w, height=h, spp=spp, ms_per_frame=ms,
                                ratio_to_native=ms / native_ms))
        server.append(_server(SERVER_DENOISE, scale, w, h, spp, float(np.median([s.denoise_ms for s in clean])), native_ms, ms))
        server.append(_server(SERVER_ACCUMULATE, scale, w, h, spp, float(np.median(chain_ms[1:] or [0.0])), native_ms, ms))
        if progress:
            progress(scale)
    if probe_side:
        server += probe(sampler, cameras[0], spp, native_ms, probe_side)
    return bandwidth, server
