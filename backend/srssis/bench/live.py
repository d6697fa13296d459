"""Table 1 at the live spp (Settings.live_spp): what a live session streams, judged against Table
1's reference of the view, through the same path (the live encoder, the client's shader in
Chromium), beside the pixel streams a server could send at that spp.

Methods, per magnification s (a sample of w/s × h/s at the live spp, the view's camera, the
bench's seed):
- srssis: the raw sample, as Table 1's srssis;
- srssis denoised: the same sample's irradiance through the server's denoiser (OIDN);
- srssis denoised + accumulated: the view as a live session has it on arriving there: APPROACH
  earlier samples at the poses it passed through on the way (the camera translated sideways by
  −3, −2, −1 × STEP_M = 0.125 m: 0.5 m/s at 4 samples/s; seeds seed + 3, + 2, + 1), each
  accumulated onto the last one's History by the server's own LocalRenderer, then this very sample
  accumulated onto them (srssis.render.accumulate) and denoised;
- srssis denoised + accumulated, client sun (scenes with a sun the client draws): the same, every
  sample without its sun's direct light (srssis.render.sun), which the client draws;
- native at equal server time: full-resolution radiance (jittered) at equal_time_spp, the spp
  that spends the srssis sample's path samples (pixels × spp on the same renderer, the proxy for
  equal render time), at least 1; both renders' times are measured (warm) and kept in the rows;
and once per view (×1):
- native pixel streaming: full-resolution radiance at the live spp, jittered (as Table 1's);
- native pixel streaming denoised: that radiance through OIDN with its first-hit albedo and
  normal as auxiliary images (pyoidn.denoise(colour, albedo, normal, hdr=True)), as a denoising
  pixel stream would send it.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from srssis.bench.outer import translated
from srssis.bench.quality import (ACCUMULATED, DENOISED, NATIVE, NATIVE_DENOISED, NATIVE_EQUAL_TIME, SRSSIS, Case, View,
                                  denoised, show_samples, streamed_radiance, streamed_sample)
from srssis.bench.rows import ACCUMULATED_SUN, NATIVE_EQUAL_TIME_DENOISED
from srssis.camera import Camera
from srssis.render import denoise
from srssis.render import sun as sun_modes
from srssis.render.accumulate import History, reproject
from srssis.render.jobs import SampleJob
from srssis.render.sampler import Sample, Sampler
from srssis.render.service import LocalRenderer

APPROACH = 3  # earlier samples a live session has of the view on arriving at it
STEP_M = 0.125  # metres between them: 0.5 m/s at 4 samples/s

NOTES = [
    "Table 1 at the live spp (srssis.bench.live): Table 1's views and references, samples at the live spp. srssis "
    "denoised: the same sample's irradiance through the server's denoiser (OIDN RT, HDR, irradiance alone: "
    "srssis.render.denoise). srssis denoised + accumulated: the view as a live session has it on arriving there: "
    f"{APPROACH} earlier live samples at the camera translated sideways by "
    + ", ".join(f"−{k * STEP_M:g}" for k in range(APPROACH, 0, -1)) + " m (0.5 m/s at 4 samples/s, their own seeds), "
    "each accumulated onto the last by the server's LocalRenderer (srssis.render.accumulate), then the judged sample "
    "accumulated onto them and denoised.",
    "native pixel streaming denoised: full-resolution radiance at the live spp through OIDN with its first-hit albedo "
    "and normal as auxiliary images (pyoidn.denoise(colour, albedo, normal, hdr=True)). native at equal server time: "
    "full-resolution radiance at max(1, round(live spp × sample pixels ÷ display pixels)) spp: equal path samples on the "
    "same renderer stand in for equal render time; both renders' measured times (warm) are its rows' render_ms; "
    "native at equal server time, denoised: that frame through OIDN as the denoised native is.",
    "Flicker at rest (srssis.bench.flicker): independent live samples of the resting first pose, each through the "
    "encoder and the client (measured on the client's output); the mean absolute change between successive frames, "
    "÷ the same between the view's two independently seeded references. denoised + accumulated: each sample "
    "accumulated onto the previous one (at rest, the progressive average up to the history cap).",
    "Tables 4 and 5 run at the live spp, each stream raw, denoised, and denoised + accumulated (each sample onto the "
    "previous along the path; with interpolation, onto the previous sample sent). Bandwidth at constant quality "
    "(uncapped; the ratios) and at the live sessions' 1.5 Mbit/s cap (clipped: below 97 % of constant quality). "
    "The denoiser and the accumulation are server rows of their own (÷ the sample's render), with a 150² probe sample.",
]


def equal_time_spp(sample_pixels: int, display_pixels: int, spp: int) -> int:
    """The spp at which a display_pixels render spends the path samples of a sample_pixels × spp
    one (the same renderer, so about its render time), rounded, at least 1."""
    return max(1, round(spp * sample_pixels / display_pixels))


def sample_size(view: View, scale: float) -> tuple[int, int]:
    return max(1, math.ceil(view.width / scale)), max(1, math.ceil(view.height / scale))


def timed_render(sampler: Sampler, camera: Camera, width: int, height: int, spp: int, seed: int) -> Sample:
    """A render whose render_ms is warm: the same render once before it (compiling its kernels
    for this size and spp), then again (bit-identical: same seed)."""
    sampler.render(camera, width, height, spp, seed)
    return sampler.render(camera, width, height, spp, seed)


def denoised_radiance(sample: Sample) -> tuple[np.ndarray, float]:
    """A full-resolution frame's radiance through OIDN with its first-hit albedo and normal as
    auxiliary images, as a denoising pixel stream would do: (radiance, milliseconds)."""
    import pyoidn

    t0 = time.perf_counter()
    colour = np.ascontiguousarray(np.maximum(np.nan_to_num(sample.radiance), 0), np.float32)
    albedo = np.ascontiguousarray(np.clip(sample.albedo, 0, 1), np.float32)
    normal = np.ascontiguousarray(sample.normal, np.float32)
    clean = pyoidn.denoise(colour, albedo, normal, hdr=True, quality=denoise.settings()["quality"])
    clean = np.maximum(np.nan_to_num(clean, nan=0.0, posinf=0.0, neginf=0.0), 0)
    return clean, 1000 * (time.perf_counter() - t0)


def approach_history(sampler: Sampler, camera: Camera, width: int, height: int, spp: int, seed: int,
                     steps: int = APPROACH, step_m: float = STEP_M, sun: str = sun_modes.SAMPLE) -> History | None:
    """What a live session holds on arriving at `camera` (see the module's docstring): the History
    of `steps` samples at poses sideways of it, −steps … −1 × step_m, each accumulated onto the last
    by the server's LocalRenderer (not denoised: the history is the accumulated irradiance)."""
    renderer = LocalRenderer(max_scenes=1, sampler_factory=lambda _: sampler)
    history = None
    for k in range(steps, 0, -1):
        job = SampleJob(str(sampler.scene.path), translated(camera, -k * step_m, 0.0), width, height, spp, seed + k, sun=sun)
        history = History.of(renderer.sample(job, history=history))
    return history


def accumulated(sample: Sample, history: History | None) -> Sample:
    """The sample accumulated onto `history` and denoised: what LocalRenderer.sample streams."""
    prior = None if history is None else reproject(history, sample.camera, sample.position, sample.normal, sample.valid)
    return replace(sample, prior=prior, denoiser=denoise.OIDN)


def _show(page, view: View, case: Case, method: str, sample: Sample, codec_name: str) -> None:
    message, _, _, size = streamed_sample(sample.finish(), view.scene, codec_name)
    case.images[method] = show_samples(page, view.scene, [message], msaa=True)
    case.bytes_per_frame[method] = size
    case.extra[method] = {"render_ms": sample.render_ms, "denoise_ms": sample.denoise_ms}


def magnified_live_case(page, sampler: Sampler, view: View, scale: float, spp: int, seed: int, codec_name: str,
                        natives: dict[int, dict]) -> Case:
    """The srssis methods at one magnification, and native at equal server time (rendered once per
    spp: `natives` holds them by spp, (image, bytes, render ms))."""
    w, h = sample_size(view, scale)
    camera = view.aspect_camera.with_aspect(w / h)
    history = approach_history(sampler, camera, w, h, spp, seed)  # its renders warm this size's kernels
    raw = sampler.render(camera, w, h, spp, seed)
    case = Case(scale, sample_pixels=w * h)
    page.evaluate("(o) => window.srssis.setOptions(o)", {"scale": scale, "msaa": True})
    for method, sample in ((SRSSIS, raw), (DENOISED, denoised(raw)), (ACCUMULATED, accumulated(raw, history))):
        _show(page, view, case, method, sample, codec_name)
    if sun_modes.client_draws(sampler.scene):
        sunless = sampler.render(camera, w, h, spp, seed, sun=sun_modes.CLIENT)
        before = approach_history(sampler, camera, w, h, spp, seed, sun=sun_modes.CLIENT)
        _show(page, view, case, ACCUMULATED_SUN, accumulated(sunless, before), codec_name)
    equal = equal_time_spp(w * h, view.width * view.height, spp)
    if equal not in natives:
        full = timed_render(sampler.texel_centred(False), view.aspect_camera, view.width, view.height, equal, seed)
        clean, clean_ms = denoised_radiance(full)
        natives[equal] = {NATIVE_EQUAL_TIME: (*streamed_radiance(full.radiance, codec_name), full.render_ms, 0.0),
                          NATIVE_EQUAL_TIME_DENOISED: (*streamed_radiance(clean, codec_name), full.render_ms, clean_ms)}
    for method, (image, size, ms, denoise_ms) in natives[equal].items():
        case.images[method], case.bytes_per_frame[method] = image, size
        case.extra[method] = {"sample_pixels": view.width * view.height, "spp": equal, "render_ms": ms, "denoise_ms": denoise_ms}
    return case


def native_live_case(sampler: Sampler, view: View, spp: int, seed: int, codec_name: str) -> Case:
    """Native pixel streaming at the live spp, raw and denoised with albedo and normal (×1)."""
    full = timed_render(sampler.texel_centred(False), view.aspect_camera, view.width, view.height, spp, seed)
    clean, ms = denoised_radiance(full)
    case = Case(1.0, sample_pixels=view.width * view.height)
    for method, radiance, denoise_ms in ((NATIVE, full.radiance, 0.0), (NATIVE_DENOISED, clean, ms)):
        case.images[method], case.bytes_per_frame[method] = streamed_radiance(radiance, codec_name)
        case.extra[method] = {"render_ms": full.render_ms, "denoise_ms": denoise_ms}
    return case


def live_cases(page, sampler: Sampler, view: View, scales, spp: int, seed: int, codec_name: str, progress=None) -> list[Case]:
    """Every method of the module at every magnification, then the ×1 natives (last)."""
    natives: dict[int, dict] = {}
    cases = []
    for scale in scales:
        cases.append(magnified_live_case(page, sampler, view, scale, spp, seed, codec_name, natives))
        if progress:
            progress(scale)
    cases.append(native_live_case(sampler, view, spp, seed, codec_name))
    return cases
