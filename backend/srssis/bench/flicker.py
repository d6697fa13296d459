"""Flicker at rest: how much what the user sees changes from one sample to the next on a camera
that does not move, against how much the reference's own noise would.

For a view and each magnification: `frames` independent live-spp samples of the resting camera
(seeds seed, seed + 1, …), each sent as Table 1 sends one (the live encoder, then the client's
shader in Chromium: the measure is on the client's output, the user's image) in three ways:
- srssis: each raw sample alone;
- srssis denoised: each sample's irradiance denoised (OIDN), alone;
- srssis denoised + accumulated: each sample accumulated onto the previous one's History (at rest
  the progressive average, up to the accumulator's history cap) and denoised.
The flicker of a method is frame_change of its frames, the mean absolute change between
successive frames (display-referred, [0, 1]); its ratio is that over the same measure between the
view's two independently seeded references (each at ref_spp): 1 would flicker no more than two
converged renders differ.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from srssis.bench.live import accumulated, sample_size
from srssis.bench.metrics import display_float
from srssis.bench.quality import ACCUMULATED, DENOISED, SRSSIS, View, denoised, show_samples, streamed_sample
from srssis.bench.references import CEILING_SEEDS, reference_radiance
from srssis.bench.rows import FlickerRow
from srssis.render.accumulate import History
from srssis.render.sampler import Sampler

MEASURED_ON = "client output"


def frame_change(frames: Sequence[np.ndarray]) -> float:
    """The mean absolute change between successive frames: over pixels, channels and the
    len(frames) − 1 pairs."""
    if len(frames) < 2:
        raise ValueError("frame_change needs at least two frames")
    return float(np.mean([np.abs(np.asarray(b, np.float64) - np.asarray(a, np.float64)).mean()
                          for a, b in zip(frames, frames[1:])]))


def reference_change(view: View, ref_spp: int, sampler: Sampler | None = None) -> float:
    """frame_change between the view's two seeded references (cached, as Table 1's)."""
    pair = [display_float(reference_radiance(view.path, view.aspect_camera, view.width, view.height, ref_spp, seed=s,
                                             sampler=sampler)) for s in CEILING_SEEDS]
    return frame_change(pair)


def variants(sampler: Sampler, view: View, scale: float, spp: int, seed: int, frames: int) -> dict[str, list]:
    """The samples each method shows, oldest first."""
    w, h = sample_size(view, scale)
    camera = view.aspect_camera.with_aspect(w / h)
    raws = [sampler.render(camera, w, h, spp, seed + k) for k in range(frames)]
    chain, history = [], None
    for raw in raws:
        chain.append(accumulated(raw, history).finish())
        history = History.of(chain[-1])
    return {SRSSIS: raws, DENOISED: [denoised(s) for s in raws], ACCUMULATED: chain}


def measure(page, sampler: Sampler, view: View, scales, spp: int, seed: int, codec_name: str, frames: int,
            ref_spp: int, progress=None) -> list[FlickerRow]:
    """Rows for every method at every magnification (the page shows `view`: quality.open_view)."""
    ref = reference_change(view, ref_spp, sampler)
    rows = []
    for scale in scales:
        page.evaluate("(o) => window.srssis.setOptions(o)", {"scale": scale, "msaa": True})
        for method, samples in variants(sampler, view, scale, spp, seed, frames).items():
            shown = [show_samples(page, view.scene, [streamed_sample(s, view.scene, codec_name)[0]], msaa=True) for s in samples]
            change = frame_change(shown)
            rows.append(FlickerRow(scene=view.scene, pose=view.pose, width=view.width, height=view.height, scale=scale,
                                   method=method, spp=spp, frames=frames, change=change, reference_change=ref,
                                   ratio=change / ref if ref > 0 else float("inf"), ref_spp=ref_spp, measured_on=MEASURED_ON))
        if progress:
            progress(scale)
    return rows
