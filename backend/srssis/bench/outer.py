"""The outer filter on and off after the camera moved away from the sample's viewpoint (the
paper's Table 2): PSNR over the whole frame, over the pixels the sample saw and over those it did
not, and the fraction of pixels where the outer ring engaged (from the NumPy twin, which matches
the shader to 1/255, on the client's own G-buffer).

After the translations (RESTED_MOVES) the table also judges a view that rested where the sample
was taken, the display there while the jitter cycle of a resting live session came (history on),
and then moved to the present camera in one step: the display history's gain across a move.
In a scene with a sun the client draws, SUN_CONFIG is the first configuration with samples that
leave the sun to the client (srssis.render.sun)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from srssis.camera import Camera
from srssis.render import sun as sun_modes
from srssis.bench.metrics import mse, psnr, psnr_from_mse
from srssis.bench.rows import OuterRow
from srssis.twin.superres import OUTER, Params, filter_sample, seen_by_sample
from srssis.bench.quality import (View, adequate_reference, jitter_cycle, open_view, redraw, render_sample, sample_frame,
                                  show_samples, streamed_sample, view_buffers)

SAMPLE_SCALE = 2  # the sample has half the present resolution, as in the paper
PRESENT_FOV = 60.0
CONFIGS = {"sample 90°, present 60°": 90.0, "equal FOV 60°": 60.0}  # config → sample FOV
SUN_CONFIG = "sample 90°, present 60°, client sun"  # scenes with a sun the client draws: the first, without its sun


def configs_of(sampler) -> dict[str, tuple[float, str]]:
    """config → (sample FOV, sun mode) for this scene."""
    configs = {name: (fov, sun_modes.SAMPLE) for name, fov in CONFIGS.items()}
    if sun_modes.client_draws(sampler.scene):
        configs[SUN_CONFIG] = (next(iter(CONFIGS.values())), sun_modes.CLIENT)
    return configs


def translated(camera: Camera, right: float, back: float) -> Camera:
    """Moved `right` metres along its right axis and `back` metres along its back axis."""
    m = camera.matrix.copy()
    m[:3, 3] += m[:3, 0] * right + m[:3, 2] * back
    return camera.model_copy(update={"matrixWorld": m.T.ravel().tolist()})


def _yawed(camera: Camera, degrees: float) -> Camera:
    """Turned about the world's up axis through the camera."""
    t = math.radians(degrees)
    c, s = math.cos(t), math.sin(t)
    rot = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    m = camera.matrix.copy()
    m[:3, :3] = rot @ m[:3, :3]
    return camera.model_copy(update={"matrixWorld": m.T.ravel().tolist()})


# move → where the sample was taken, relative to the present camera that then moved: the present
# camera is the scene's pose itself (a view a user can have, inside the scene), the sample a step
# behind it in time (1 m to its left, 1 m in front of it, turned the other way).
MOVES = {
    "1 m lateral": lambda c: translated(c, -1.0, 0.0),
    "1 m backward": lambda c: translated(c, 0.0, -1.0),
    "15° rotation": lambda c: _yawed(c, -15.0),
    "20° rotation": lambda c: _yawed(c, -20.0),
}
RESTED_MOVES = ("1 m lateral", "1 m backward")  # also judged after the view rested where the sample was taken
RESTED = "{config}, rested there (jitter cycle, history)"


def _masked_psnr(image: np.ndarray, ref: np.ndarray, mask: np.ndarray) -> float:
    return psnr_from_mse(mse(image[mask], ref[mask])) if mask.any() else math.nan


def masks_of(page, sample, received, mapping, params: Params) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Covered, seen by the sample, and outer ring engaged (from the twin), on the page's own G-buffer."""
    buffers, frame = view_buffers(page), sample_frame(sample, received, mapping)
    _, classes = filter_sample(buffers, frame, SAMPLE_SCALE, params)
    return np.flipud(buffers.covered), np.flipud(seen_by_sample(buffers, frame)), np.flipud(classes == OUTER)


def rested_then_moved(page, sampler, view: View, before: Camera, present: Camera, sample_camera: Camera, w: int, h: int,
                      spp: int, seed: int, codec_name: str) -> tuple[np.ndarray, tuple, tuple]:
    """A user who rested at `before` (the display there) while a jitter cycle of samples came, as
    a live session sends it, then moved to `present` in one step: the page's image there, with the
    display history on and the outer filter on, and the last sample's (sample, received, mapping)."""
    aspect = view.width / view.height
    page.evaluate("() => window.srssis.clearSamples()")
    page.evaluate("(c) => window.srssis.setCamera(c)", before.with_aspect(aspect).model_dump())
    page.evaluate("(o) => window.srssis.setOptions(o)", {"history": True, "outer": True})
    cycle = jitter_cycle(sampler, view, sample_camera, w, h, SAMPLE_SCALE, spp, seed, codec_name)
    for _, (message, *_) in cycle:
        page.evaluate("(m) => window.srssis.loadSample(m)", message)
        page.evaluate("() => window.srssis.renderFrame()")
    page.evaluate("(c) => window.srssis.setCamera(c)", present.with_aspect(aspect).model_dump())
    last, (_, received, mapping, _) = cycle[-1]
    return redraw(page), (last, received, mapping)


def measure(page, server: str, sampler, view: View, spp: int, seed: int, codec_name: str, ref_spp: int,
            ref_spp_max: int, progress=None) -> tuple[list[OuterRow], list[tuple[str, dict, np.ndarray]]]:
    """Rows for every move and configuration, and (title, images, reference) for the image grids."""
    present = replace(view, camera=view.aspect_camera.model_copy(update={"fov": PRESENT_FOV}))
    w, h = math.ceil(view.width / SAMPLE_SCALE), math.ceil(view.height / SAMPLE_SCALE)
    params = Params(outer=True)
    rows, grids = [], []
    open_view(page, server, present)
    page.evaluate("(o) => window.srssis.setOptions(o)", {"scale": SAMPLE_SCALE, "msaa": True, "outer": True})
    for move, sample_pose in MOVES.items():
        images, masks = {}, {}
        for config, (sample_fov, sun) in configs_of(sampler).items():
            camera = sample_pose(present.camera).model_copy(update={"fov": sample_fov}).with_aspect(w / h)
            sample = render_sample(sampler, view, camera, w, h, spp, seed, sun=sun)
            message, received, mapping, _ = streamed_sample(sample, view.scene, codec_name)
            images[(config, True)] = show_samples(page, view.scene, [message], outer=True)
            images[(config, False)] = redraw(page, outer=False)
            masks[config] = masks_of(page, sample, received, mapping, params)
            if move in RESTED_MOVES and sun == sun_modes.SAMPLE:
                rested = RESTED.format(config=config)
                images[(rested, True)], last = rested_then_moved(page, sampler, view, sample_pose(present.camera),
                                                                 present.camera, camera, w, h, spp, seed, codec_name)
                masks[rested] = masks_of(page, *last, params)
        best = lambda ref: max(psnr(image, ref) for image in images.values())  # noqa: E731
        ref, noise = adequate_reference(present, ref_spp, ref_spp_max, best, sampler=sampler)
        for (config, outer), image in images.items():
            covered, seen, engaged = masks[config]
            rows.append(OuterRow(scene=view.scene, pose=view.pose, move=move, config=config, outer=outer,
                                 width=view.width, height=view.height, sample_width=w, sample_height=h,
                                 psnr=psnr(image, ref), psnr_seen=_masked_psnr(image, ref, seen),
                                 psnr_unseen=_masked_psnr(image, ref, covered & ~seen),
                                 seen_fraction=float(seen.sum() / max(covered.sum(), 1)),
                                 engaged_fraction=float(engaged.sum() / max(covered.sum(), 1)) if outer else 0.0,
                                 ceiling=noise["ceiling"], ref_spp=noise["spp"]))
        grids.append((f"{view.scene}, {move}", {f"{c}, outer {'on' if o else 'off'}": im for (c, o), im in images.items()}, ref))
        if progress:
            progress(move)
    return rows, grids
