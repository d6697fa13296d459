"""Reconstruction quality (the paper's Table 1): the real client's image, from samples that went
through the real video codec, against a converged full-resolution Mitsuba reference, beside
baselines given the same sample (same camera, seed, spp and pixel count) and the same display
transform.

Methods, per magnification s (sample w/s × h/s):
- srssis: the client's shader (MSAA 4×) on the eq. 4 irradiance;
- srssis (no MSAA): the same shader, one sample per pixel;
- srssis denoised: the shader on the same sample's irradiance through the server's denoiser
  (srssis.render.denoise, OIDN), as a live session streams it;
- srssis (direct estimate): the shader on irradiance estimated without the ratio (srssis.render.direct);
- bilinear irradiance: the NumPy twin's bilinear irradiance upsampling (no edge-stopping) on the
  client's own G-buffer at pixel centres;
- bicubic radiance / FSR 1 EASU radiance: the sample's low-resolution radiance, tone-mapped,
  streamed and upscaled on the client (what a low-resolution pixel stream plus upscaling gives);
  rendered jittered (anti-aliased pixels, as a pixel stream would be) where srssis samples texel centres;
- native pixel streaming (s = 1): full-resolution radiance at the same spp through the codec (jittered).
- srssis (no history): the shader with the client's display-resolution history off (the paper's
  filter alone: web/passes/HistoryPass.js), where srssis has it on as the page does;
- srssis jittered ×k² (history): a resting view's k × k cycle of jittered samples
  (srssis.render.jitter), each at the same spp through the codec, taken in by the history one by
  one at the view's camera, as a resting live session sends them: as many paths in all as native
  (at ×2 and ×4: JITTERED_SCALES);
- srssis, client sun / srssis jittered ×k², client sun (scenes with a directional light): the same
  two from samples without the sun's direct light, which the client draws with a shadow map
  (srssis.render.sun, web/passes/SunShadowPass.js).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from srssis.stream import codec
from srssis.camera import Camera
from srssis.stream.display import to_display
from srssis.bench.metrics import display_float, flip, psnr, psnr_noise_corrected, ssim
from srssis.bench.references import CEILING_SEEDS, cached_spp, noise_ceiling, reference_radiance, reference_sample
from srssis.stream.sample_io import encode_sample
from srssis.render import denoise, jitter
from srssis.render import sun as sun_modes
from srssis.render.sampler import Sample, Sampler
from srssis.twin.superres import SampleFrame, ViewBuffers, bilinear_irradiance
from srssis.bench import upscale
from srssis.bench.client import draw_and_read, open_client, read_buffer, sample_message
from srssis.bench.rows import (ACCUMULATED, CLIENT_SUN, DENOISED, JITTERED, JITTERED_SUN, NATIVE, NATIVE_DENOISED, NATIVE_EQUAL_TIME,  # noqa: F401
                               NO_HISTORY, SRSSIS, QualityRow)  # ACCUMULATED and the live natives: srssis.bench.live's
from srssis.bench.video import transmit, transmit_irradiance

SAMPLE_SEED = 11  # far from the references' seeds: a sample never repeats a reference's paths
CEILING_MARGIN_DB = 6.0  # a reference's ceiling stands this far above the best figure it judges

NO_MSAA, DIRECT = "srssis (no MSAA)", "srssis (direct estimate)"  # and SRSSIS, NATIVE, DENOISED (rows)
JITTERED_SCALES = (2, 4)  # the goals' magnifications: k² samples per view (36 at ×6 would double a quick bench's browser time)
BILINEAR, BICUBIC, EASU = "bilinear irradiance", "bicubic radiance", "FSR 1 EASU radiance"


@dataclass
class View:
    """One view the bench judges: a scene (its name on the server, and its file), a named pose,
    the display size."""

    scene: str
    path: Path
    pose: str
    camera: Camera
    width: int
    height: int
    background: tuple = (0.0, 0.0, 0.0)  # what the client clears to where no geometry is

    @property
    def aspect_camera(self) -> Camera:
        return self.camera.with_aspect(self.width / self.height)


@dataclass
class Case:
    """What every method showed for one view at one magnification, and what it cost."""

    scale: float
    images: dict[str, np.ndarray] = field(default_factory=dict)  # display-referred [0, 1], row 0 at the top
    sample_pixels: int = 0
    bytes_per_frame: dict[str, int] = field(default_factory=dict)
    extra: dict[str, dict] = field(default_factory=dict)  # per method: its row's own fields (NotRequired ones, sample_pixels)


def denoised(sample: Sample) -> Sample:
    """The same sample (its paths, its prior) with its irradiance through the server's denoiser."""
    return replace(sample, denoiser=denoise.OIDN)


def reference(scene, camera: Camera, width: int, height: int, spp: int, progress=None, sampler: Sampler | None = None) -> tuple[np.ndarray, dict]:
    """The mean of the two seeded references, and its noise: the ceiling of the pair plus 3 dB,
    as averaging two independent estimates halves the variance."""
    pair_stats = noise_ceiling(scene, camera, width, height, spp, progress=progress, sampler=sampler)
    pair = [reference_radiance(scene, camera, width, height, spp, seed=s) for s in CEILING_SEEDS]
    noise = {"ceiling": pair_stats["psnr"] + 10 * math.log10(2), "noise_variance": pair_stats["noise_variance"] / 2, "spp": 2 * spp}
    return display_float(0.5 * (pair[0] + pair[1])), noise


def sample_frame(sample: Sample, encoded: np.ndarray, mapping: codec.Mapping) -> SampleFrame:
    """A sample as the twin takes it (rows up, as WebGL holds them), from the bytes the client got."""
    gbuffer = np.concatenate([sample.normal, sample.depth[..., None]], axis=-1)
    irr = sample.irradiance[sample.valid]
    return SampleFrame(camera=sample.camera, irradiance=np.flipud(codec.decode(encoded, mapping)).astype(np.float64),
                       gbuffer=np.flipud(gbuffer).astype(np.float32), mean_irradiance=irr.mean(0) if irr.size else np.zeros(3))


def redraw(page, **options) -> np.ndarray:
    if options:
        page.evaluate("(o) => window.srssis.setOptions(o)", options)
    return draw_and_read(page)[..., :3].astype(np.float64) / 255.0


def show_samples(page, scene: str, messages: list[dict], **options) -> np.ndarray:
    """The client's final image for these sample messages (oldest first)."""
    page.evaluate("() => window.srssis.clearSamples()")
    for message in messages:
        page.evaluate("(m) => window.srssis.loadSample(m)", message)
    return redraw(page, **options)


def show_in_turn(page, messages: list[dict], **options) -> np.ndarray:
    """The client's final image after these sample messages came one by one, a frame drawn after
    each (so the display history takes each in, as a live page does)."""
    page.evaluate("() => window.srssis.clearSamples()")
    if options:
        page.evaluate("(o) => window.srssis.setOptions(o)", options)
    for message in messages[:-1]:
        page.evaluate("(m) => window.srssis.loadSample(m)", message)
        page.evaluate("() => window.srssis.renderFrame()")
    page.evaluate("(m) => window.srssis.loadSample(m)", messages[-1])
    return redraw(page)


def jitter_cycle(sampler: Sampler, view: View, camera: Camera, w: int, h: int, scale: float, spp: int, seed: int,
                 codec_name: str, sun: str = sun_modes.SAMPLE) -> list[tuple[Sample, tuple[dict, np.ndarray, codec.Mapping, int]]]:
    """The samples a resting live session sends of `camera` at this magnification (its jitter
    cycle), each with what the client receives of it (streamed_sample)."""
    cycle = []
    for k, offset in enumerate(jitter.sequence(jitter.cells(scale))):
        sample = render_sample(sampler, view, camera.with_jitter(offset), w, h, spp, seed + 1 + k, footprint=jitter.footprint(scale), sun=sun)
        cycle.append((sample, streamed_sample(sample, view.scene, codec_name)))
    return cycle


def jittered_case(page, sampler: Sampler, view: View, camera: Camera, w: int, h: int, scale: float, spp: int, seed: int,
                  codec_name: str, sun: str = sun_modes.SAMPLE) -> tuple[np.ndarray, int]:
    """A resting view's jitter cycle at this magnification, shown in turn: (image, mean bytes per frame)."""
    streamed = [s for _, s in jitter_cycle(sampler, view, camera, w, h, scale, spp, seed, codec_name, sun)]
    return show_in_turn(page, [s[0] for s in streamed], history=True), int(np.mean([s[3] for s in streamed]))


def view_buffers(page) -> ViewBuffers:
    position, normal, albedo, emissive = (read_buffer(page, n) for n in ("position", "normal", "albedo", "emissive"))
    return ViewBuffers(position[..., :3], normal[..., :3], albedo[..., :3], emissive[..., :3], position[..., 3] > 0.5)


def streamed_sample(sample: Sample, scene: str, codec_name: str) -> tuple[dict, np.ndarray, codec.Mapping, int]:
    """The sample as the client receives it over the video stream: its message (with the decoded
    bytes in place of the encoder's input), the decoded bytes, the mapping, the frame's size."""
    encoded, mapping = encode_sample(sample)
    sent = transmit_irradiance([encoded], codec=codec_name)
    return sample_message(sample, scene, encoded=sent.frames[0]), sent.frames[0], mapping, sent.bytes_per_frame[0]


def streamed_radiance(radiance: np.ndarray, codec_name: str) -> tuple[np.ndarray, int]:
    """A tone-mapped radiance image through the video stream: (display image [0, 1], bytes)."""
    sent = transmit([to_display(radiance)], codec=codec_name)
    return sent.frames[0].astype(np.float64) / 255.0, sent.bytes_per_frame[0]


def render_sample(sampler: Sampler, view: View, camera: Camera, width: int, height: int, spp: int, seed: int,
                  texel_centre: bool | None = None, footprint: float = 0.0, sun: str = sun_modes.SAMPLE) -> Sample:
    """`Sampler.render_progressive`, cached on disk like the references (bit-identical either way),
    so a repeated bench run judges the very same samples without rendering them again. Texel-centred
    as the sampler is, unless `texel_centre` says otherwise."""
    centre = sampler.texel_centre if texel_centre is None else texel_centre
    return reference_sample(view.path, camera, width, height, spp, seed=seed, sampler=sampler, texel_centre=centre,
                            footprint=footprint, sun=sun)


def native_case(sampler: Sampler, view: View, spp: int, seed: int, codec_name: str) -> Case:
    full = render_sample(sampler, view, view.aspect_camera, view.width, view.height, spp, seed, texel_centre=False)
    image, size = streamed_radiance(full.radiance, codec_name)
    return Case(1.0, {NATIVE: image}, view.width * view.height, {NATIVE: size})


def magnified_case(page, sampler: Sampler, view: View, scale: float, spp: int, seed: int, codec_name: str,
                   direct_sampler=None) -> Case:
    """Every method at one magnification, from one sample (and, for the direct estimate, the same
    camera, seed and spp estimated the other way)."""
    w, h = max(1, math.ceil(view.width / scale)), max(1, math.ceil(view.height / scale))
    camera = view.aspect_camera.with_aspect(w / h)
    sample = render_sample(sampler, view, camera, w, h, spp, seed)
    case = Case(scale, sample_pixels=w * h)
    page.evaluate("(o) => window.srssis.setOptions(o)", {"scale": scale, "msaa": True})
    message, received, mapping, size = streamed_sample(sample, view.scene, codec_name)
    case.images[SRSSIS] = show_samples(page, view.scene, [message])
    case.images[NO_MSAA] = redraw(page, msaa=False)
    case.images[NO_HISTORY] = show_samples(page, view.scene, [message], msaa=True, history=False)
    page.evaluate("(o) => window.srssis.setOptions(o)", {"history": True})
    colour, _ = bilinear_irradiance(view_buffers(page), sample_frame(sample, received, mapping), background=view.background)
    case.images[BILINEAR] = np.flipud(display_float(colour))
    case.bytes_per_frame.update({SRSSIS: size, NO_MSAA: size, BILINEAR: size, NO_HISTORY: size})
    if scale in JITTERED_SCALES:
        case.images[JITTERED], case.bytes_per_frame[JITTERED] = jittered_case(page, sampler, view, camera, w, h, scale, spp, seed, codec_name)
    if sun_modes.client_draws(sampler.scene):  # the same, the sun drawn by the client
        without = render_sample(sampler, view, camera, w, h, spp, seed, sun=sun_modes.CLIENT)
        message, _, _, case.bytes_per_frame[CLIENT_SUN] = streamed_sample(without, view.scene, codec_name)
        case.images[CLIENT_SUN] = show_samples(page, view.scene, [message], msaa=True)
        if scale in JITTERED_SCALES:
            case.images[JITTERED_SUN], case.bytes_per_frame[JITTERED_SUN] = jittered_case(
                page, sampler, view, camera, w, h, scale, spp, seed, codec_name, sun_modes.CLIENT)
    message, _, _, size = streamed_sample(denoised(sample), view.scene, codec_name)
    case.images[DENOISED] = show_samples(page, view.scene, [message], msaa=True)
    case.bytes_per_frame[DENOISED] = size
    if direct_sampler is not None:
        direct = direct_sampler(camera, w, h, spp, seed)
        message, _, _, size = streamed_sample(direct, view.scene, codec_name)
        case.images[DIRECT] = show_samples(page, view.scene, [message], msaa=True)
        case.bytes_per_frame[DIRECT] = size
    pixels = render_sample(sampler, view, camera, w, h, spp, seed, texel_centre=False) if sampler.texel_centre else sample
    low, size = streamed_radiance(pixels.radiance, codec_name)
    case.images[BICUBIC] = upscale.bicubic(low, view.height, view.width)
    case.images[EASU] = upscale.fsr1(low, view.height, view.width)
    case.bytes_per_frame.update({BICUBIC: size, EASU: size})
    return case


def open_view(page, server: str, view: View) -> None:
    open_client(page, server, scene=view.scene, width=view.width, height=view.height, scale=2, msaa=1)
    page.evaluate("(c) => window.srssis.setCamera(c)", view.aspect_camera.model_dump())


def score(view: View, cases: list[Case], ref: np.ndarray, noise: dict, extra: dict | None = None) -> tuple[list[QualityRow], dict]:
    """Rows of Table 1 for these cases against this reference (each with `extra`'s keys added),
    and (mean, map) of FLIP by (scale, method)."""
    rows, maps = [], {}
    for case in cases:
        for method, image in case.images.items():
            maps[(case.scale, method)] = flip(ref, image)
            mean_flip = maps[(case.scale, method)][0]
            rows.append(QualityRow(scene=view.scene, pose=view.pose, width=view.width, height=view.height,
                                   scale=case.scale, method=method, psnr=psnr(image, ref),
                                   psnr_corrected=psnr_noise_corrected(image, ref, noise["noise_variance"]),
                                   ssim=ssim(image, ref), flip=mean_flip, ceiling=noise["ceiling"], ref_spp=noise["spp"],
                                   sample_pixels=case.sample_pixels, bytes_per_frame=case.bytes_per_frame.get(method),
                                   **(extra or {})))
            rows[-1].update(case.extra.get(method, {}))  # the method's own fields (its sample_pixels, spp, timings)
    return rows, maps


def adequate_reference(view: View, ref_spp: int, ref_spp_max: int, best_psnr, progress=None,
                       sampler: Sampler | None = None) -> tuple[np.ndarray, dict]:
    """The view's reference, its spp doubled (cached runs continue) until its ceiling stands
    CEILING_MARGIN_DB above best_psnr(reference), or ref_spp_max is reached. It starts from the
    longest pair already cached within ref_spp_max, when that is longer than ref_spp."""
    both = [set(cached_spp(view.path, view.aspect_camera, view.width, view.height, seed=s)) for s in CEILING_SEEDS]
    spp = max([ref_spp, *(n for n in both[0] & both[1] if n <= ref_spp_max)])
    while True:
        ref, noise = reference(view.path, view.aspect_camera, view.width, view.height, spp, progress, sampler)
        noise["margin_met"] = bool(noise["ceiling"] >= best_psnr(ref) + CEILING_MARGIN_DB)
        if noise["margin_met"] or 2 * spp > ref_spp_max:
            return ref, noise
        spp *= 2


def judge(view: View, cases: list[Case], ref_spp: int, ref_spp_max: int, extra: dict | None = None, progress=None,
          sampler: Sampler | None = None):
    """Rows of Table 1 for the cases against an adequate reference: (rows, reference, noise, FLIP maps)."""
    best = lambda ref: max(psnr(image, ref) for case in cases for image in case.images.values())  # noqa: E731
    ref, noise = adequate_reference(view, ref_spp, ref_spp_max, best, progress, sampler)
    rows, maps = score(view, cases, ref, noise, extra)
    return rows, ref, noise, maps
