"""Texture filtering, beside Table 1: the client's albedo against the reference's, which the path
tracer's box filter integrates over each pixel. It shows how much of a scene's error is texture
filtering rather than super-resolution.

The reference albedo is Mitsuba's `albedo` AOV through the same box-filtered sensor as the
references, many paths per pixel, from two independently seeded renders: their mean is judged
against, and their agreement (+3 dB for the mean of two) is the row's ceiling. The client's albedo
is read two ways: `readBuffer('albedo')` (float, one fragment at each pixel centre) and the final
image's `albedo` view (the 4× MSAA forward pass resolved, 8-bit sRGB), each with the footprint taps
(the client's default) and with one hardware lookup per pixel (`texture_taps: 1`, the client before
them). PSNR and SSIM are on 8-bit sRGB, as an albedo is shown.

Also here: the forward pass's own surface buffers for the NumPy twin (srssis.twin.footprint),
which needs each pixel's uv, uv derivatives and material, and each material's textures.
"""

from __future__ import annotations

import math

import numpy as np

from srssis.bench.client import draw_and_read, read_buffer
from srssis.bench.metrics import psnr, ssim
from srssis.bench.references import CEILING_SEEDS
from srssis.bench.rows import ALBEDO_CENTRES, ALBEDO_FOOTPRINT, ALBEDO_MSAA, ALBEDO_ONE_TAP, AlbedoRow
from srssis.camera import Camera
from srssis.render.sampler import Sampler, pass_seed
from srssis.scene.gltf_reader import GltfReader
from srssis.stream.display import srgb8
from srssis.twin.footprint import MaterialMaps, MipTexture, srgb_decode

ALBEDO_SPP = 2048  # per seed; the mean of two seeds is judged against
PASS_SPP = 128

_WRAP = {10497: "repeat", 33071: "clamp", 33648: "mirror"}

# Per material of the SR pass (in the order of its materialIndex): the glTF texture of each map.
MATERIALS_JS = """() => {
  const app = window.srssis.app;
  const assoc = app.loaded.gltf.parser.associations;
  const index = (t) => (t ? (assoc.get(t)?.textures ?? null) : null);
  const maps = (t) => (t ? {texture: index(t), mipmapped: t.generateMipmaps} : null);
  return [...app.pipeline.srPass.materials.values()].map((m) => ({
    index: m.uniforms.materialIndex.value,
    base_color: m.uniforms.baseColor.value.toArray(),
    map: m.uniforms.hasMap.value ? maps(m.uniforms.map.value) : null,
    emissive: m.uniforms.emissiveColor.value.toArray(),
    emissive_map: m.uniforms.hasEmissiveMap.value ? maps(m.uniforms.emissiveMap.value) : null,
  }));
}"""


def client_materials(page, scene_path) -> list[MaterialMaps]:
    """The SR pass's materials as the twin takes them, textures read from the scene's file."""
    reader = GltfReader(scene_path)
    cache: dict[tuple, MipTexture] = {}

    def texture(spec):
        if spec is None or spec["texture"] is None:
            return None
        key = (spec["texture"], spec["mipmapped"])
        if key not in cache:
            tex = reader.gltf.textures[spec["texture"]]
            sampler = reader.gltf.samplers[tex.sampler] if tex.sampler is not None else None
            wrap = _WRAP.get((sampler.wrapS if sampler else None) or 10497, "repeat")
            cache[key] = MipTexture.from_srgb(reader.image(tex.source), wrap, spec["mipmapped"])
        return cache[key]

    described = sorted(page.evaluate(MATERIALS_JS), key=lambda m: m["index"])
    return [MaterialMaps(np.asarray(m["base_color"]), texture(m["map"]), np.asarray(m["emissive"]), texture(m["emissive_map"]))
            for m in described]


def surface_inputs(page) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The forward pass's uv and uv_derivatives outputs and coverage, rows bottom-up."""
    uv = read_buffer(page, "uv")
    return uv, read_buffer(page, "uv_derivatives"), uv[..., 3] > 0.5


# --- the reference ---------------------------------------------------------------------------

def render_albedo(sampler: Sampler, camera: Camera, width: int, height: int, spp: int, seed: int) -> np.ndarray:
    """Mitsuba's albedo AOV averaged over spp box-filtered paths per pixel: (H, W, 3), row 0 at the top."""
    spec = {"type": "aov", "aovs": "albedo:albedo"}
    passes = [PASS_SPP] * (spp // PASS_SPP) + ([spp % PASS_SPP] if spp % PASS_SPP else [])
    total = np.zeros((height, width, 3))
    for k, n in enumerate(passes):
        total += n * sampler.render_integrator(spec, camera, width, height, n, pass_seed(seed, k))[..., -3:]
    return total / spp


def reference_albedo(sampler: Sampler, camera: Camera, width: int, height: int, spp: int = ALBEDO_SPP) -> tuple[np.ndarray, dict]:
    """The mean of two seeded albedo renders, and {ceiling, spp} (the ceiling of the pair + 3 dB)."""
    pair = [render_albedo(sampler, camera, width, height, spp, seed) for seed in CEILING_SEEDS]
    ceiling = psnr(srgb8(pair[0]) / 255.0, srgb8(pair[1]) / 255.0) + 10 * math.log10(2)
    return 0.5 * (pair[0] + pair[1]), {"ceiling": ceiling, "spp": 2 * spp}


# --- the client ------------------------------------------------------------------------------

def client_albedo(page, readout: str, **options) -> np.ndarray:
    """The client's linear albedo, row 0 at the top: at pixel centres, or as the final image shows it."""
    page.evaluate("(o) => window.srssis.setOptions(o)", options)
    if readout == ALBEDO_CENTRES:
        return np.flipud(read_buffer(page, "albedo")[..., :3]).astype(np.float64)
    page.evaluate("() => window.srssis.setOptions({view: 'albedo', msaa: true})")
    return srgb_decode(draw_and_read(page)[..., :3])


def measure(page, view, sampler: Sampler, spp: int = ALBEDO_SPP, defaults: dict | None = None) -> list[AlbedoRow]:
    """Rows for one view (a srssis.bench.quality.View already open in the page): each readout with
    the footprint taps and with one tap, against the reference albedo. `defaults`: the client's
    texture options to restore (the page's own when None)."""
    current = page.evaluate("() => window.srssis.options")
    restore = defaults or {k: v for k, v in current.items() if k.startswith("texture_")}
    ref, noise = reference_albedo(sampler, view.aspect_camera, view.width, view.height, spp)
    shown_ref = srgb8(ref) / 255.0
    rows = []
    try:
        for method, options in ((ALBEDO_FOOTPRINT, restore), (ALBEDO_ONE_TAP, {**restore, "texture_taps": 1})):
            for readout in (ALBEDO_CENTRES, ALBEDO_MSAA):
                image = srgb8(client_albedo(page, readout, **options)) / 255.0
                rows.append(AlbedoRow(scene=view.scene, pose=view.pose, width=view.width, height=view.height, method=method,
                                      readout=readout, psnr=psnr(image, shown_ref), ssim=ssim(image, shown_ref),
                                      mean_difference=float(np.abs(image.mean((0, 1)) - shown_ref.mean((0, 1))).max()),
                                      ceiling=noise["ceiling"], ref_spp=noise["spp"]))
    finally:
        page.evaluate("(o) => window.srssis.setOptions(o)", {**restore, "view": current["view"], "msaa": current["msaa"]})
    return rows
