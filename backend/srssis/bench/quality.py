"""Reconstruction quality (the paper's Table 1): the real client's image against a converged
full-resolution Mitsuba reference, beside baselines on the same inputs."""

from __future__ import annotations

import math

import numpy as np

from .. import codec
from ..camera import Camera
from ..display import to_display
from ..gltf import load_gltf
from ..metrics import psnr, psnr_noise_corrected
from ..references import CEILING_SEEDS, noise_ceiling, reference_radiance, reference_sample
from ..sample_io import encode_sample
from ..sampler import Sample
from ..scenes import registry
from ..superres import SampleFrame, ViewBuffers, bilinear_irradiance
from .client import open_client, read_buffer, read_pixels, sample_message

SAMPLE_SEED = 11  # far from the references' seeds: a sample never repeats a reference's paths


def display(radiance: np.ndarray) -> np.ndarray:
    """Radiance → the display-referred image in [0, 1] that the client shows."""
    return to_display(radiance).astype(np.float64) / 255.0


def reference(scene, camera: Camera, width: int, height: int, spp: int) -> tuple[np.ndarray, dict]:
    """The mean of the two seeded references, and its noise: the ceiling of the pair plus 3 dB,
    as averaging two independent estimates halves the variance."""
    pair_stats = noise_ceiling(scene, camera, width, height, spp)
    pair = [reference_radiance(scene, camera, width, height, spp, seed=s) for s in CEILING_SEEDS]
    noise = {"ceiling": pair_stats["psnr"] + 10 * math.log10(2), "noise_variance": pair_stats["noise_variance"] / 2, "spp": 2 * spp}
    return display(0.5 * (pair[0] + pair[1])), noise


def decoded_irradiance(sample: Sample) -> np.ndarray:
    """The irradiance exactly as the client decodes it, through the 8-bit mapping (rows down)."""
    encoded, mapping = encode_sample(sample)
    return codec.decode(encoded, mapping)


def sample_frame(sample: Sample) -> SampleFrame:
    """A server sample as the twin takes it (rows up, as WebGL holds them)."""
    gbuffer = np.concatenate([sample.normal, sample.depth[..., None]], axis=-1)
    irr = sample.irradiance[sample.valid]
    return SampleFrame(camera=sample.camera, irradiance=np.flipud(decoded_irradiance(sample)).astype(np.float64),
                       gbuffer=np.flipud(gbuffer).astype(np.float32), mean_irradiance=irr.mean(0) if irr.size else np.zeros(3))


def client_image(page, server, scene: str, camera: Camera, width: int, height: int, scale: float, samples, **options) -> np.ndarray:
    """The client's final image (display-referred, [0, 1], rows down) for these samples (oldest first)."""
    open_client(page, server, scene=scene, width=width, height=height, scale=scale, **options)
    page.evaluate("(c) => window.srssis.setCamera(c)", camera.model_dump())
    for sample in samples:
        page.evaluate("(m) => window.srssis.loadSample(m)", sample_message(sample, scene))
    return redraw(page)


def redraw(page, **options) -> np.ndarray:
    if options:
        page.evaluate("(o) => window.srssis.setOptions(o)", options)
    page.evaluate("() => window.srssis.renderFrame()")
    return read_pixels(page)[..., :3].astype(np.float64) / 255.0


def view_buffers(page) -> ViewBuffers:
    position, normal, albedo, emissive = (read_buffer(page, n) for n in ("position", "normal", "albedo", "emissive"))
    return ViewBuffers(position[..., :3], normal[..., :3], albedo[..., :3], emissive[..., :3], position[..., 3] > 0.5)


def measure(page, server, scene: str, pose: str, size: int, scales, ref_spp: int, sample_spp: int, progress=None) -> list[dict]:
    """Rows of {scene, pose, scale, method, psnr, psnr_corrected, ceiling} for SRSSIS (the shader
    with MSAA, and at pixel centres) and bilinear irradiance upsampling (pixel centres), all on
    the same sample and against the same reference."""
    data = load_gltf(registry.resolve(scene))
    camera = data.poses[pose].with_aspect(1.0)
    env = data.environment
    background = env["radiance"] if env and env["type"] == "constant" else (0.0, 0.0, 0.0)  # as the client clears
    ref, noise = reference(scene, camera, size, size, ref_spp)
    rows = []
    for scale in scales:
        side = math.ceil(size / scale)
        sample = reference_sample(scene, camera, side, side, sample_spp, seed=SAMPLE_SEED)
        images = {"srssis": client_image(page, server, scene, camera, size, size, scale, [sample], msaa=1)}
        images["srssis (no MSAA)"] = redraw(page, msaa=False)
        colour, _ = bilinear_irradiance(view_buffers(page), sample_frame(sample), background=background)
        images["bilinear irradiance"] = np.flipud(display(colour))
        for method, image in images.items():
            rows.append({"scene": scene, "pose": pose, "size": size, "scale": scale, "method": method,
                         "psnr": psnr(image, ref), "psnr_corrected": psnr_noise_corrected(image, ref, noise["noise_variance"]),
                         "ceiling": noise["ceiling"], "ref_spp": noise["spp"], "sample_spp": sample_spp})
        if progress:
            progress(scene, scale)
    return rows
