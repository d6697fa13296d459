"""Sample buffers whose every path starts from the ray through its texel's centre.

Eq. 4's I = (L − Le) / albedo is one surface's irradiance only where L, Le and the albedo all
describe one point. A film jitters each path over its pixel, so a texel that straddles a
silhouette averages two surfaces (their radiance and their albedo) and the ratio is neither's
irradiance; the client then hands that mix to the one surface its pixel-centre G-buffer names
(dark or bright rims along edges). Here every path of a texel leaves through the texel's centre,
the ray the G-buffer (Sampler's pixel-centre `sample_ray` + `ray_intersect`) traces (but for a
nudge: CENTRE), so the irradiance, the albedo and the G-buffer describe the same point. Anti-aliasing is the client's:
it super-resolves at display resolution.

The first hit is the same for all of a texel's paths, so its emission (the max_depth 1 `path`
integrator) and albedo (the `aov` integrator) are exact from one ray per texel; the radiance
averages `spp` paths of the radiance integrator, in launches of at most MAX_RAYS rays (whole
texels' worth of paths per launch: memory stays bounded, and the kernels, whose sizes and spp are
opaque, compile once per shape and integrator).
"""

from __future__ import annotations

import math

import numpy as np

from srssis import SrssisError
from srssis.render.shapes import KERNELS, Shape
from srssis.render.variant import mitsuba

MAX_RAYS = 2**20  # camera rays per launch at most (but one path per texel at least)
# Where in its texel the ray starts (film pixels): the centre, nudged by a thousandth of a pixel
# (unequally per axis). Exact centres of a symmetric view land exactly on shared triangle edges
# (cornell's 0.2 m wall grid), and such rays slip through the edge: 78 texels over 9 sizes of
# cornell's default view, none after the nudge. (Sampler's G-buffer still traces the exact centres:
# the same surface a thousandth of a pixel away, except that it misses on those edges.)
CENTRE = (0.5 + 2**-10, 0.5 + 3 * 2**-12)
VERSION = 1  # of what a texel-centred pass computes: cached texel-centred samples are keyed by it


def chunk_seed(seed: int, chunk: int) -> int:
    """The sampler seed of a pass's chunk k of paths: chunk 0 uses the pass's seed, later chunks a
    hash of it (not seed + k·c, which would repeat another pass's seed: sampler.pass_seed)."""
    if chunk == 0:
        return seed & 0xFFFFFFFF
    x = (seed * 0x9E3779B97F4A7C15 + chunk * 0xBF58476D1CE4E5B9) & 0xFFFFFFFFFFFFFFFF
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & 0xFFFFFFFFFFFFFFFF
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & 0xFFFFFFFFFFFFFFFF
    return (x ^ (x >> 31)) & 0xFFFFFFFF


def spp_per_launch(pixels: int, spp: int, max_rays: int | None = None) -> int:
    """Paths per texel in one launch: all spp where they fit in max_rays, else as many as fit (≥ 1)."""
    return max(1, min(spp, (MAX_RAYS if max_rays is None else max_rays) // max(1, pixels)))


def film_offset(view: Shape):
    """Where in its texel a sample's rays start (film pixels, y down): CENTRE, moved by the
    camera's jitter (texels, y up). Opaque: a jitter is data, not a literal that compiles a kernel."""
    mi = mitsuba()
    import drjit as dr

    jx, jy = view.camera.jitter
    return dr.opaque(mi.Float, CENTRE[0] + jx), dr.opaque(mi.Float, CENTRE[1] - jy)


def _centre_rays(sensor, view: Shape, per_texel: int, footprint: float = 0.0, seed: int = 0):
    """width × height × per_texel rays, texel-major (the per_texel rays of texel i are i·n .. i·n + n − 1),
    each through its texel's centre (film row 0 at the top), or, with a `footprint` (texels), through
    a point drawn uniformly in the footprint × footprint square around it (seeded by `seed`), and
    their weights."""
    mi = mitsuba()
    import drjit as dr

    width, height = view.render_width, view.render_height
    index = dr.arange(mi.UInt32, width * height * per_texel) // dr.opaque(mi.UInt32, per_texel)  # one kernel for any count
    w = dr.opaque(mi.UInt32, width)
    ox, oy = film_offset(view)
    x, y = mi.Float(index % w) + ox, mi.Float(index // w) + oy
    if footprint > 0:
        u = _independent(footprint_seed(seed), width * height * per_texel).next_2d()
        size = dr.opaque(mi.Float, footprint)
        x, y = x + (u.x - 0.5) * size, y + (u.y - 0.5) * size
    film = mi.Point2f(x / width, y / height)
    return sensor.sample_ray_differential(0.0, 0.5, film, mi.Point2f(0.5, 0.5))


def check_footprint(footprint: float) -> None:
    if not (math.isfinite(footprint) and 0.0 <= footprint <= 1.0):
        raise SrssisError(f"a footprint is 0 to 1 texels (got {footprint})")


def footprint_seed(seed: int) -> int:
    """The seed of a launch's ray positions in their footprint: apart from its paths' seed."""
    return chunk_seed(seed ^ 0x5A17F00D, 1)


def _independent(seed: int, size: int):
    mi = mitsuba()
    sampler = mi.load_dict({"type": "independent"})
    sampler.seed(seed & 0xFFFFFFFF, size)
    return sampler


def _image(values, width: int, height: int) -> np.ndarray:
    """A drjit Color3f over the width × height texels as a float64 (H, W, 3) array."""
    return np.array(values, dtype=np.float64).T.reshape(height, width, 3)


def first_hit(scene, sensor, view: Shape, emission_integrator, albedo_integrator, owner=None) -> dict[str, np.ndarray]:
    """Emission and albedo of each texel's centre ray: exact, as every centred path shares its first
    hit. (H, W, 3) float32 each, cropped to the sample, row 0 at the top."""
    mi = mitsuba()
    import drjit as dr

    KERNELS.use((owner, "centred/first-hit", view.key()))
    width, height = view.render_width, view.render_height
    ray, weight = _centre_rays(sensor, view, 1)
    sampler = _independent(0, width * height)  # max_depth 1 draws nothing that reaches its result
    emission, _, _ = emission_integrator.sample(scene, sampler, ray)
    _, _, aovs = albedo_integrator.sample(scene, sampler, ray)
    emission = mi.Color3f(emission) * weight
    albedo = mi.Color3f(aovs[0], aovs[1], aovs[2])
    dr.eval(emission, albedo)
    return {"emission": view.crop(_image(emission, width, height).astype(np.float32)),
            "albedo": view.crop(_image(albedo, width, height).astype(np.float32))}


def _launch_means(sensor, view: Shape, spp: int, seed: int, trace, footprint: float = 0.0,
                  max_rays: int | None = None) -> dict[str, np.ndarray]:
    """The means over spp rays per texel of what `trace(ray, weight, sampler)` gives ({name: Color3f}
    per ray), in launches of whole spp per texel, launch k seeded chunk_seed(seed, k): (H, W, 3)
    float32 each, cropped to the sample, row 0 at the top."""
    import drjit as dr

    width, height = view.render_width, view.render_height
    per_launch = spp_per_launch(width * height, spp, max_rays)
    totals: dict[str, np.ndarray] = {}
    done = 0
    for k in range((spp + per_launch - 1) // per_launch):
        n = min(per_launch, spp - done)
        ray, weight = _centre_rays(sensor, view, n, footprint, chunk_seed(seed, k))
        values = trace(ray, weight, _independent(chunk_seed(seed, k), width * height * n))
        dr.eval(*values.values())  # one launch for all channels, then one block sum per channel
        for name, v in values.items():
            totals[name] = totals.get(name, 0.0) + _image(dr.block_sum(v, n) if n > 1 else v, width, height)
        done += n
    return {name: view.crop((total / spp).astype(np.float32)) for name, total in totals.items()}


def radiance(scene, sensor, view: Shape, integrator, spp: int, seed: int, owner=None, tag: str = "radiance",
             max_rays: int | None = None) -> np.ndarray:
    """The mean of spp paths of `integrator` per texel, every one from the texel's centre ray:
    (H, W, 3) float32, cropped to the sample, row 0 at the top. Launch k of a pass is seeded
    chunk_seed(seed, k)."""
    mi = mitsuba()
    KERNELS.use((owner, f"centred/{tag}", view.key()))

    def trace(ray, weight, sampler):
        return {"radiance": mi.Color3f(integrator.sample(scene, sampler, ray)[0]) * weight}

    return _launch_means(sensor, view, spp, seed, trace, max_rays=max_rays)["radiance"]


def footprint_buffers(scene, sensor, view: Shape, spp: int, seed: int, radiance_integrator, emission_integrator,
                      albedo_integrator, footprint: float, owner=None, tag: str = "radiance",
                      max_rays: int | None = None) -> dict[str, np.ndarray]:
    """Radiance, emission and albedo, each the mean over the same spp rays per texel, drawn in the
    footprint × footprint texels around its centre: eq. 4's ratio of these means is the footprint's
    irradiance, weighted by albedo (a shadow edge inside it averaged, as a film's pixel is; a
    silhouette inside it mixed in proportion to what each side reflects, as the client's MSAA
    mixes its albedo). (H, W, 3) float32 each, cropped to the sample, row 0 at the top."""
    mi = mitsuba()
    KERNELS.use((owner, f"centred/footprint/{tag}", view.key()))

    def trace(ray, weight, sampler):
        value = radiance_integrator.sample(scene, sampler, ray)[0]
        emission = emission_integrator.sample(scene, sampler, ray)[0]
        aovs = albedo_integrator.sample(scene, sampler, ray)[2]
        return {"radiance": mi.Color3f(value) * weight, "emission": mi.Color3f(emission) * weight,
                "albedo": mi.Color3f(aovs[0], aovs[1], aovs[2])}

    return _launch_means(sensor, view, spp, seed, trace, footprint, max_rays)


def render_pass(scene, sensor, view: Shape, spp: int, seed: int, radiance_integrator, emission_integrator,
                albedo_integrator, owner=None, tag: str = "radiance", footprint: float = 0.0) -> dict[str, np.ndarray]:
    """One pass of texel-centred buffers: radiance (spp paths), emission and albedo (exact); with a
    `footprint` (texels), all three over the same rays spread over it (footprint_buffers)."""
    if footprint > 0:
        return footprint_buffers(scene, sensor, view, spp, seed, radiance_integrator, emission_integrator,
                                 albedo_integrator, footprint, owner, tag)
    buffers = {"radiance": radiance(scene, sensor, view, radiance_integrator, spp, seed, owner, tag)}
    buffers.update(first_hit(scene, sensor, view, emission_integrator, albedo_integrator, owner))
    return buffers


__all__ = ["CENTRE", "MAX_RAYS", "VERSION", "check_footprint", "chunk_seed", "film_offset", "first_hit", "footprint_buffers", "footprint_seed", "radiance", "render_pass", "spp_per_launch"]
