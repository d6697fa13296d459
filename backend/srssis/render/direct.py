"""A direct estimate of screen-space irradiance: an alternative to eq. 4's ratio I = (L − Le)/albedo.

A path tracer whose first vertex is a *white* Lambertian (albedo 1, two-sided: it faces the camera
ray, as the G-buffer's normals do) and whose later vertices are the ordinary path tracer with the
scene's real materials. For a diffuse surface its expectation is I = E/π, the quantity eq. 4
estimates, but there is no division: no wrong ratio where radiance and albedo average different
sub-pixel samples (texture and silhouette edges), no undefined channel where the albedo is 0.

At the first hit it adds (a) next-event estimation (`scene.sample_emitter_direction`: area lights,
point/spot/directional lights, the environment) and (b) one cosine-sampled direction, whose
emitted radiance is MIS-weighted against (a) (power heuristic, delta lights weight 1) and whose
reflected radiance comes from Mitsuba's own `path` integrator with max_depth − 1, so the path
lengths match those of the radiance that eq. 4 divides (max_depth counts path segments).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, fields

import numpy as np

from srssis.camera import Camera
from srssis import conventions
from srssis.render.estimate import fill_from_neighbours
from srssis.render.sampler import Sample, Sampler, check_max_depth, check_resolution
from srssis.render import plugins

INTEGRATOR = "srssis_direct_irradiance"


def _make_class(mi):
    import drjit as dr

    mis_weight = plugins.mis_weight

    class DirectIrradianceIntegrator(plugins.first_vertex_base(mi)):
        """Per camera ray: E/π at the first hit as seen by a white two-sided Lambertian; 0 on a miss."""

        def sample(self, scene, sampler, ray, medium=None, active=True):
            active, si, hit = self.first_hit(scene, ray, active)
            result = mi.Spectrum(0.0)
            if self.max_depth < 2:  # max_depth 1: the radiance is the emission alone, so I = 0
                return result, hit, [dr.select(hit, 1.0, 0.0)]
            # The white Lambertian's side is the one the camera ray arrives from.
            side = dr.select(mi.Frame3f.cos_theta(si.wi) < 0, -1.0, 1.0)

            # (a) next-event estimation
            ds, em_weight = scene.sample_emitter_direction(si, sampler.next_2d(hit), True, hit)
            cos_em = side * mi.Frame3f.cos_theta(si.to_local(ds.d))
            active_em = hit & (ds.pdf != 0) & (cos_em > 0)
            pdf_bsdf_em = dr.maximum(cos_em, 0) * dr.inv_pi
            mis_em = dr.select(ds.delta, 1.0, mis_weight(ds.pdf, pdf_bsdf_em))
            result += dr.select(active_em, em_weight * (pdf_bsdf_em * mis_em), 0.0)

            # (b) one cosine-sampled direction: weight f·cos/pdf = 1 for the white Lambertian
            wo = mi.warp.square_to_cosine_hemisphere(sampler.next_2d(hit))
            pdf_bsdf = mi.warp.square_to_cosine_hemisphere_pdf(wo)
            wo.z *= side
            active_b = hit & (pdf_bsdf > 0)
            ray2 = si.spawn_ray(si.to_world(wo))
            si2 = scene.ray_intersect(ray2, ray_flags=mi.RayFlags.All, coherent=False, active=active_b)
            ds2 = mi.DirectionSample3f(scene, si=si2, ref=si)
            emitter2 = si2.emitter(scene, active_b)  # the environment where ray2 missed
            le2 = emitter2.eval(si2, active_b)
            pdf_em2 = scene.pdf_emitter_direction(si, ds2, active_b)
            result += dr.select(active_b, le2 * mis_weight(pdf_bsdf, pdf_em2), 0.0)
            if self.path is not None:
                # `path` counts what ray2 hits in full (its first vertex has no MIS): take it out.
                l2, _, _ = self.path.sample(scene, sampler, mi.RayDifferential3f(ray2), None, active_b & si2.is_valid())
                result += dr.select(active_b & si2.is_valid(), dr.maximum(l2 - le2, 0.0), 0.0)
            return dr.select(hit, result, 0.0), hit, [dr.select(hit, 1.0, 0.0)]

        def aov_names(self):
            return ["coverage"]  # the fraction of the pixel's rays that hit geometry

        def to_string(self):
            return f"DirectIrradianceIntegrator[max_depth={self.max_depth}]"

    return DirectIrradianceIntegrator


def register() -> None:
    """Register the integrator with Mitsuba for the selected variant (idempotent)."""
    plugins.register(INTEGRATOR, _make_class)


def integrator_spec(max_depth: int) -> dict:
    """The direct estimator's Mitsuba integrator (registered first): what Sampler.render_integrator
    and Sampler.integrator take."""
    register()
    return {"type": INTEGRATOR, "max_depth": max_depth}


def render_direct(sampler: Sampler, camera: Camera, width: int, height: int, spp: int, seed: int = 0,
                  max_depth: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The direct estimate's pixel means and the fraction of each pixel's rays that hit geometry:
    ((H, W, 3), (H, W)) float32, row 0 at the top. A missed ray counts 0 in the irradiance."""
    check_resolution(width, height, spp)
    max_depth = sampler.max_depth if max_depth is None else check_max_depth(max_depth)
    image = sampler.render_integrator(integrator_spec(max_depth), camera, width, height, spp, seed)
    return np.ascontiguousarray(image[..., :3]), np.ascontiguousarray(image[..., 3])


def render_direct_irradiance(sampler: Sampler, camera: Camera, width: int, height: int, spp: int, seed: int = 0,
                             max_depth: int | None = None) -> np.ndarray:
    """The direct irradiance estimate, float32 (H, W, 3), row 0 at the top, 0 where the ray missed
    (a pixel's mean over all its rays: a silhouette pixel half covered is half as bright)."""
    return render_direct(sampler, camera, width, height, spp, seed, max_depth)[0]


@dataclass
class DirectSample(Sample):
    """A Sample whose irradiance is the direct estimate (its other buffers come from Sampler.render).

    `irradiance` is the mean over the pixel's rays that hit geometry (direct / coverage), as eq. 4's
    ratio is (its albedo counts only those rays too), so a silhouette against the void is not dimmed
    by its coverage. `valid` follows estimate_irradiance's rule: a pixel some of whose rays hit and
    whose albedo is defined or which is lit; a G-buffer hit none of whose rays hit borrows from its
    neighbours; a missed pixel is invalid and 0. Unlike eq. 4, a lit black surface is valid.
    """

    direct: np.ndarray | None = None  # (H, W, 3) mean over all rays of the direct estimate (misses 0)
    coverage: np.ndarray | None = None  # (H, W) fraction of the rays that hit geometry

    def estimate(self) -> tuple[np.ndarray, np.ndarray]:
        eps = conventions.constants()["irradiance"]["albedo_epsilon"]
        cov = np.asarray(self.coverage, np.float32)[..., None]
        with np.errstate(divide="ignore", invalid="ignore"):
            irr = np.where(cov > 0, np.asarray(self.direct, np.float32) / np.where(cov > 0, cov, 1), 0)
        irr = np.maximum(np.nan_to_num(irr, nan=0.0, posinf=0.0, neginf=0.0), 0)
        known = (cov[..., 0] > 0) & ((self.albedo > eps).any(-1) | (irr.sum(-1) > 0))
        # a pixel whose centre hit but none of whose rays did (silhouettes at low spp) borrows, as in eq. 4
        irr = fill_from_neighbours(irr, known, self.hit & ~known)
        valid = known | (self.hit & (irr.sum(-1) > 0))
        irr[~valid] = 0
        return irr.astype(np.float32), valid


def direct_sample(sampler: Sampler, camera: Camera, width: int, height: int, spp: int, seed: int = 0,
                  max_depth: int | None = None) -> DirectSample:
    """Sampler.render's sample with irradiance/valid from the direct estimate; render_ms counts both
    renders (the G-buffer, emission and albedo still come from Sampler.render)."""
    base = sampler.render(camera, width, height, spp, seed, max_depth)
    t0 = time.perf_counter()
    direct, coverage = render_direct(sampler, base.camera, width, height, spp, seed, base.max_depth)
    buffers = {f.name: getattr(base, f.name) for f in fields(base)}
    buffers["render_ms"] = base.render_ms + 1000 * (time.perf_counter() - t0)
    return DirectSample(**buffers, direct=direct, coverage=coverage)


__all__ = ["DirectSample", "INTEGRATOR", "direct_sample", "integrator_spec", "register", "render_direct", "render_direct_irradiance"]
