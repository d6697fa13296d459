"""The sun on the client: a sample without its first hit's direct light from directional lights.

A directional light (a sun) casts a hard shadow whose edge no G-buffer edge marks: a ×k sample
blurs it over k display pixels, and a surface the sample did not see gets no sun at all (issue 13:
the atrium's remaining error at rest and in motion). Its direct light needs no path tracing, only
a visibility test, which a rasterizer does with a shadow map at display resolution. With
`sun = "client"` the sample's radiance leaves out exactly that term: the first vertex's
next-event estimate skips emitters flagged DeltaDirection, and everything else (the sky, area,
point and spot lights, and the sun's light after one bounce) stays, so the irradiance of eq. 4 is
I − I_sun, where I_sun = E · max(0, n · −d) · V / π for a light of irradiance E travelling along d.
The client adds I_sun back per pixel (web/passes/SunShadowPass.js, superres.frag.glsl).

The integrator is Mitsuba's `path` from the second vertex on (max_depth − 1, so path lengths
match), with the first vertex written out: its emission, next-event estimation over the emitters
(MIS, power heuristic; a delta light weighs 1) without the directional ones, and one BSDF-sampled
direction, whose emitted radiance is MIS-weighted against next-event estimation (as
srssis.render.direct does for its white Lambertian).
"""

from __future__ import annotations

import math

import numpy as np

from srssis import SrssisError, conventions
from srssis.render import plugins
from srssis.render.variant import mitsuba

SAMPLE, CLIENT = "sample", "client"  # where a directional light's direct light is computed
INTEGRATOR = "srssis_sunless_first_vertex"


def settings() -> dict:
    return conventions.constants()["sun"]


def modes() -> tuple[str, ...]:
    return SAMPLE, CLIENT


def check_mode(mode: str) -> None:
    if mode not in modes():
        raise SrssisError(f"sun is one of {', '.join(modes())} (got {mode!r})")


def directional_lights(scene) -> list:
    """The scene's (srssis.scene.gltf.Scene) directional lights: what the client draws with `sun = "client"`."""
    return [light for light in scene.lights if light.kind == "directional"]


def client_draws(scene) -> bool:
    """Whether the scene has a directional light and the client can draw all of them (max_lights)."""
    return 0 < len(directional_lights(scene)) <= int(settings()["max_lights"])


def effective(scene, mode: str) -> str:
    """What a sample of `scene` asked for `mode` is: CLIENT only where the client draws the
    scene's sun (client_draws), else SAMPLE, its sun in it."""
    check_mode(mode)
    return CLIENT if mode == CLIENT and client_draws(scene) else SAMPLE


def kernel_tag(mode: str) -> str:
    """What a radiance kernel's key gets for `mode`: nothing for the paper's sample."""
    return "" if mode == SAMPLE else f"/sun-{mode}"


def _make_class(mi):
    import drjit as dr

    mis_weight = plugins.mis_weight

    class SunlessFirstVertexIntegrator(plugins.first_vertex_base(mi)):
        """Radiance along camera rays, less the direct light of directional lights at the first hit."""

        def sample(self, scene, sampler, ray, medium=None, active=True):
            active, si, hit = self.first_hit(scene, ray, active)
            result = mi.Spectrum(si.emitter(scene, active).eval(si, active))  # the environment where it missed
            if self.max_depth < 2:
                return result, hit, []
            ctx = mi.BSDFContext()
            bsdf = si.bsdf(ray)

            # next-event estimation without the directional lights
            active_e = hit & mi.has_flag(bsdf.flags(), mi.BSDFFlags.Smooth)
            ds, em_weight = scene.sample_emitter_direction(si, sampler.next_2d(active_e), True, active_e)
            active_e &= (ds.pdf != 0) & ~mi.has_flag(ds.emitter.flags(), mi.EmitterFlags.DeltaDirection)
            bsdf_val, bsdf_pdf = bsdf.eval_pdf(ctx, si, si.to_local(ds.d), active_e)
            mis_e = dr.select(ds.delta, 1.0, mis_weight(ds.pdf, bsdf_pdf))
            result += dr.select(active_e, em_weight * bsdf_val * mis_e, 0.0)

            # one BSDF-sampled direction
            bs, bsdf_weight = bsdf.sample(ctx, si, sampler.next_1d(hit), sampler.next_2d(hit), hit)
            active_b = hit & (bs.pdf > 0) & dr.any(mi.unpolarized_spectrum(bsdf_weight) != 0)
            ray2 = si.spawn_ray(si.to_world(bs.wo))
            si2 = scene.ray_intersect(ray2, ray_flags=mi.RayFlags.All, coherent=False, active=active_b)
            ds2 = mi.DirectionSample3f(scene, si=si2, ref=si)
            le2 = si2.emitter(scene, active_b).eval(si2, active_b)
            delta = mi.has_flag(bs.sampled_type, mi.BSDFFlags.Delta)
            pdf_em2 = scene.pdf_emitter_direction(si, ds2, active_b & ~delta)
            mis_b = dr.select(delta, 1.0, mis_weight(bs.pdf, pdf_em2))
            result += dr.select(active_b, bsdf_weight * le2 * mis_b, 0.0)
            if self.path is not None:
                # `path` counts what ray2 hits in full (its first vertex has no MIS): take it out.
                more = active_b & si2.is_valid()
                l2, _, _ = self.path.sample(scene, sampler, mi.RayDifferential3f(ray2), None, more)
                result += dr.select(more, bsdf_weight * dr.maximum(l2 - le2, 0.0), 0.0)
            return result, hit, []

        def aov_names(self):
            return []

        def to_string(self):
            return f"SunlessFirstVertexIntegrator[max_depth={self.max_depth}]"

    return SunlessFirstVertexIntegrator


def register() -> None:
    """Registers the integrator with Mitsuba for the selected variant (idempotent)."""
    plugins.register(INTEGRATOR, _make_class)


def radiance_spec(max_depth: int, mode: str) -> dict:
    """The radiance integrator of a sample whose sun is drawn where `mode` says."""
    check_mode(mode)
    if mode == SAMPLE:
        return {"type": "path", "max_depth": max_depth}
    register()
    return {"type": INTEGRATOR, "max_depth": max_depth}


def visibility(mi_scene, position: np.ndarray, normal: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """1 where a ray from each point (H, W, 3), nudged off its surface along the normal, toward a
    light travelling along `direction` reaches nothing, else 0: (H, W) float32."""
    mi = mitsuba()
    points = np.asarray(position, np.float64).reshape(-1, 3)
    normals = np.asarray(normal, np.float64).reshape(-1, 3)
    toward = -np.asarray(direction, np.float64) / np.linalg.norm(direction)
    scale = 1e-4 * (1.0 + np.abs(points).max(axis=-1, keepdims=True))
    origin = points + normals * scale
    ray = mi.Ray3f(mi.Point3f(*origin.T.astype(np.float32)), mi.Vector3f(*np.broadcast_to(toward, origin.shape).T.astype(np.float32)))
    blocked = np.array(mi_scene.ray_test(ray), dtype=bool)
    return (~blocked).astype(np.float32).reshape(np.shape(position)[:-1])


def direct_sun(scene, mi_scene, position: np.ndarray, normal: np.ndarray, hit: np.ndarray | None = None) -> np.ndarray:
    """I_sun of every directional light of `scene` at the points (H, W, 3) with their camera-facing
    normals, ray-traced visibility: (H, W, 3) float32, 0 where `hit` is False. What a sample with
    `sun = "client"` leaves out, and what the client's shadow map approximates."""
    total = np.zeros(np.shape(position), np.float64)
    for light in directional_lights(scene):
        d = np.asarray(light.direction, np.float64) / np.linalg.norm(light.direction)
        cos = np.maximum((np.asarray(normal, np.float64) * -d).sum(-1), 0.0)
        v = visibility(mi_scene, position, normal, d) if cos.any() else np.zeros(cos.shape, np.float32)
        total += (cos * v)[..., None] * np.asarray(light.color, np.float64) / math.pi
    if hit is not None:
        total[~np.asarray(hit, bool)] = 0.0
    return total.astype(np.float32)


__all__ = ["CLIENT", "INTEGRATOR", "SAMPLE", "check_mode", "client_draws", "effective", "kernel_tag", "direct_sun", "directional_lights", "modes",
           "radiance_spec", "register", "settings", "visibility"]
