"""The motion table: the live loop simulated, deterministically, along a scene's bench camera path.

The display runs at `fps`; the server starts a sample every 1 / rate seconds (sample k at
t_k = k / rate), at the pose the client last sent (the display frame of t_k), rendered at the
live spp, and it arrives `latency` seconds later. Each display frame (time t = i / fps) is drawn
at its own pose by the client's shader in Chromium from what has arrived by then, as the live
client does: the newest sample and the one before it, blended by eq. 11's
alpha = min((t − arrival of the newest) · rate, 1) (the client's smoothed sample interval is
1 / rate when samples come at that rate). Every sample goes through the live encoder as one stream
at the sample rate (a keyframe first, then as the encoder decides).

Methods, at each magnification:
- srssis: raw samples (no denoising, no accumulation);
- srssis denoised: each sample denoised (OIDN), alone;
- srssis denoised + accumulated: each sample accumulated onto the previous one's History (as a
  live session does) and denoised;
- srssis predicted: as denoised + accumulated, each sample rendered at the pose predicted for
  the middle of its use (srssis.predict: the last two display frames' poses extrapolated by the
  time from that pose to its arrival plus one sample interval), and jittered by the next offset of
  the magnification's jitter cycle, as a live session with `predict` and `jitter` does;
- srssis predicted + history: the predicted stream with the client's display-resolution history
  (web/passes/HistoryPass.js) on, replayed in order: each sample taken in at the pose of the first
  display frame drawn after it arrived, as the live page does (the other srssis rows have it off:
  the pipeline without it);
- srssis predicted, client sun, and srssis predicted + history, client sun (scenes with a
  directional light): the same two with samples that leave the sun's direct light to the client
  (srssis.render.sun), which draws it with a shadow map at display resolution;
- pixel streaming: native full-resolution radiance at the live spp, rendered at the pose of its
  start time, same rate and latency, shown unchanged from its arrival until the next (the live
  client's pixel mode): its lag is its real cost.

K display frames, evenly spread from the first arrival to the path's end, are judged against
their own converged references. A display pixel is "seen" when its surface point is visible in
the newest sample it was drawn from (srssis.twin.superres.seen_by_sample: reprojection with a
depth test, as Table 2's); for pixel streaming, in the frame it shows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from srssis.bench.client import sample_message
from srssis.bench.metrics import psnr, psnr_from_mse
from srssis.bench.quality import View, adequate_reference, redraw, sample_frame, show_samples, view_buffers
from srssis.bench.rows import MotionRow
from srssis.bench.video import transmit, transmit_irradiance
from srssis.camera import Camera
from srssis.predict import PosePredictor
from srssis.render import denoise, jitter
from srssis.render import sun as sun_modes
from srssis.render.accumulate import History
from srssis.render.jobs import SampleJob
from srssis.render.sampler import Sample, Sampler
from srssis.render.service import LocalRenderer
from srssis.stream.display import to_display
from srssis.stream.sample_io import encode_sample
from srssis.twin.superres import SampleFrame, seen_by_sample

RAW, DENOISED, ACCUMULATED = "srssis", "srssis denoised", "srssis denoised + accumulated"
PREDICTED = "srssis predicted"  # denoised + accumulated, sampled where the camera will be
HISTORY = "srssis predicted + history"  # and the client's display history
PREDICTED_SUN, HISTORY_SUN = f"{PREDICTED}, client sun", f"{HISTORY}, client sun"  # the sun drawn by the client
PIXEL = "pixel streaming"
SRSSIS_METHODS = {RAW: (denoise.OFF, False), DENOISED: (denoise.OIDN, False), ACCUMULATED: (denoise.OIDN, True)}
EPS = 1e-9  # times are sums of fractions: a sample due exactly at a frame's time is there


# --- the timeline (pure) -------------------------------------------------------------------------

@dataclass(frozen=True)
class Shown:
    """What display frame `frame` (time `time`, s) shows: the newest sample arrived by then and the
    one before it (None where there is none), and the client's weight of the newer (eq. 11)."""

    frame: int
    time: float
    newer: int | None
    older: int | None
    alpha: float


def sample_start(k: int, rate: float) -> float:
    return k / rate


def arrival(k: int, rate: float, latency: float) -> float:
    return k / rate + latency


def pose_frame(k: int, rate: float, fps: float) -> int:
    """The display frame whose pose the server has when it starts sample k: the last one drawn by t_k."""
    return math.floor(sample_start(k, rate) * fps + EPS)


def predicted_pose(cameras: list[Camera], k: int, rate: float, fps: float, latency: float) -> Camera:
    """Sample k's camera predicted from the last two display frames' poses the server has when it
    starts it, for the middle of the sample's use: its arrival plus one sample interval (eq. 11's
    blend takes it in over that interval, and out over the next's)."""
    frame = pose_frame(k, rate, fps)
    predictor = PosePredictor()
    for i in range(max(0, frame - 1), frame + 1):
        predictor.add(1000.0 * i / fps, cameras[i])
    return predictor.predict(1000.0 * (arrival(k, rate, latency) - frame / fps + 1.0 / rate))


def shown_at(frame: int, fps: float, rate: float, latency: float) -> Shown:
    t = frame / fps
    newest = math.floor((t - latency) * rate + EPS)
    if newest < 0:
        return Shown(frame, t, None, None, 1.0)
    older = newest - 1 if newest >= 1 else None
    alpha = 1.0 if older is None else min(max((t - arrival(newest, rate, latency)) * rate, 0.0), 1.0)
    return Shown(frame, t, newest, older, alpha)


def judged_frames(frames: int, fps: float, rate: float, latency: float, count: int) -> list[int]:
    """`count` display frames (of `frames`) evenly spread from the first one drawn after the first
    sample arrived to the last; fewer where the path is too short to hold them apart."""
    first = math.ceil(arrival(0, rate, latency) * fps - EPS)
    if first > frames - 1 or count < 1:
        return []
    picks = np.rint(np.linspace(first, frames - 1, count)).astype(int) if count > 1 else np.array([first])
    return sorted({int(i) for i in picks})


def timeline(frames: int, fps: float, rate: float, latency: float, count: int) -> list[Shown]:
    if rate <= 0 or fps <= 0 or latency < 0:
        raise ValueError(f"rate and fps must be > 0 and latency ≥ 0 (rate {rate}, fps {fps}, latency {latency})")
    return [shown_at(i, fps, rate, latency) for i in judged_frames(frames, fps, rate, latency, count)]


# --- seen and unseen pixels ----------------------------------------------------------------------

def geometry_frame(sample: Sample) -> SampleFrame:
    """A sample's camera and G-buffer as the twin takes them (rows up), without its irradiance."""
    gbuffer = np.concatenate([sample.normal, sample.depth[..., None]], axis=-1)
    return SampleFrame(camera=sample.camera, irradiance=np.zeros((sample.height, sample.width, 3)),
                       gbuffer=np.flipud(gbuffer).astype(np.float32), mean_irradiance=np.zeros(3))


def seen_masks(buffers, frame: SampleFrame) -> tuple[np.ndarray, np.ndarray]:
    """(covered, seen) display pixels, row 0 at the top: seen ⊂ covered."""
    covered = np.flipud(buffers.covered)
    return covered, covered & np.flipud(seen_by_sample(buffers, frame))


def shown_masks(buffers, samples: list[Sample], shown: Shown) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(covered, seen by the newest shown sample, seen by the one before it or None)."""
    covered, seen = seen_masks(buffers, geometry_frame(samples[shown.newer]))
    older = None if shown.older is None else seen_masks(buffers, geometry_frame(samples[shown.older]))[1]
    return covered, seen, older


SEEN, UNSEEN, UNSEEN_BY_BOTH, COVERED = range(4)  # Tally's sums and counts


@dataclass
class Tally:
    """Squared errors pooled over frames, for one method: all, seen and unseen pixels, and those that
    neither shown sample saw (what a second viewpoint could fill: issue 13's item 4)."""

    psnrs: list[float]
    filled: list[float]  # each frame's PSNR with its pixels that neither sample saw as good as its seen ones
    sums: np.ndarray  # seen, unseen, unseen by both squared-error sums
    counts: np.ndarray  # seen, unseen, unseen by both, covered pixel counts

    @classmethod
    def empty(cls) -> "Tally":
        return cls([], [], np.zeros(3), np.zeros(4))

    def add(self, image: np.ndarray, ref: np.ndarray, covered: np.ndarray, seen: np.ndarray,
            seen_by_older: np.ndarray | None = None) -> None:
        """`seen`: by the newest shown sample; `seen_by_older`: by the one before it, where shown."""
        self.psnrs.append(psnr(image, ref))
        err = np.mean((np.asarray(image, np.float64) - ref) ** 2, axis=-1)
        unseen = covered & ~seen
        neither = unseen if seen_by_older is None else unseen & ~seen_by_older
        filled = err.copy()
        if seen.any():
            filled[neither] = err[seen].mean()
        self.filled.append(psnr_from_mse(float(filled.mean())))
        self.sums += [err[seen].sum(), err[unseen].sum(), err[neither].sum()]
        self.counts += [seen.sum(), unseen.sum(), neither.sum(), covered.sum()]

    def pooled(self, which: int) -> float:
        return psnr_from_mse(self.sums[which] / self.counts[which]) if self.counts[which] else math.nan

    def fraction(self, which: int) -> float:
        return float(self.counts[which] / max(self.counts[COVERED], 1))


# --- the simulation ------------------------------------------------------------------------------

def _size(width: int, height: int, scale: float) -> tuple[int, int]:
    return max(1, math.ceil(width / scale)), max(1, math.ceil(height / scale))


def srssis_streams(sampler: Sampler, view: View, poses: list[Camera], scale: float, spp: int, seed: int, rate: float,
                   codec_name: str, predicted: list[Camera] | None = None) -> dict[str, tuple[list[Sample], list[dict]]]:
    """Every srssis method's samples along the poses (PREDICTED's along `predicted`, where given),
    as the live session renders them (through the render service's LocalRenderer), and their
    messages as the client receives them."""
    renderer = LocalRenderer(sampler_factory=lambda _: sampler)
    w, h = _size(view.width, view.height, scale)
    streams = {}
    methods = [(m, d, a, poses, sun_modes.SAMPLE) for m, (d, a) in SRSSIS_METHODS.items()]
    if predicted:  # jittered as a live session jitters each new view (Scheduler._fresh_view_jitter)
        jittered = [p.with_jitter(jitter.offset(k, scale)) for k, p in enumerate(predicted)]
        methods.append((PREDICTED, *SRSSIS_METHODS[ACCUMULATED], jittered, sun_modes.SAMPLE))
        if sun_modes.client_draws(sampler.scene):  # a sun the client can draw
            methods.append((PREDICTED_SUN, *SRSSIS_METHODS[ACCUMULATED], jittered, sun_modes.CLIENT))
    for method, denoiser, accumulate, along, sun in methods:
        samples: list[Sample] = []
        for k, pose in enumerate(along):
            job = SampleJob(scene_path=str(view.path), camera=pose.with_aspect(w / h), width=w, height=h, spp=spp,
                            seed=seed + k, denoise=denoiser, sun=sun)
            history = History.of(samples[-1]) if accumulate and samples else None
            samples.append(renderer.sample(job, history=history))
        sent = transmit_irradiance([encode_sample(s)[0] for s in samples], fps=rate, codec=codec_name)
        streams[method] = (samples, [sample_message(s, view.scene, encoded=f) for s, f in zip(samples, sent.frames)])
    return streams


def pixel_stream(sampler: Sampler, view: View, poses: list[Camera], spp: int, seed: int, rate: float,
                 codec_name: str) -> tuple[list[Sample], list[np.ndarray]]:
    """Native radiance frames along the poses and what the client shows of each (display [0, 1])."""
    jittered = sampler.texel_centred(False)  # a pixel stream's pixels are anti-aliased averages (as Table 1's native)
    frames = [jittered.render(p.with_aspect(view.width / view.height), view.width, view.height, spp, seed=seed + k)
              for k, p in enumerate(poses)]
    sent = transmit([to_display(f.radiance) for f in frames], fps=rate, codec=codec_name)
    return frames, [f.astype(np.float64) / 255.0 for f in sent.frames]


def taken_in_at(k: int, rate: float, latency: float, fps: float) -> int:
    """The display frame whose drawing takes sample k into the history: the first at or after its arrival."""
    return math.ceil(arrival(k, rate, latency) * fps - EPS)


def history_images(page, cameras: list[Camera], view: View, shown: list[Shown], messages: list[dict], rate: float,
                   latency: float, fps: float) -> dict[int, np.ndarray]:
    """The judged frames' images (by frame) with the display history on, the samples replayed in
    order: each loaded and taken in at the pose of the display frame that first draws it."""
    page.evaluate("() => window.srssis.clearSamples()")
    page.evaluate("(o) => window.srssis.setOptions(o)", {"history": True})
    images, k = {}, 0
    for s in sorted(shown, key=lambda x: x.frame):
        while k <= s.newer:
            at = taken_in_at(k, rate, latency, fps)
            page.evaluate("(c) => window.srssis.setCamera(c)", cameras[at].with_aspect(view.width / view.height).model_dump())
            page.evaluate("(m) => window.srssis.loadSample(m)", messages[k])
            page.evaluate("() => window.srssis.renderFrame()")
            k += 1
        page.evaluate("(c) => window.srssis.setCamera(c)", cameras[s.frame].with_aspect(view.width / view.height).model_dump())
        images[s.frame] = redraw(page, alpha=s.alpha)
    page.evaluate("(o) => window.srssis.setOptions(o)", {"history": False})
    return images


def measure(page, sampler: Sampler, view: View, cameras: list[Camera], scales: list[float], spp: int, rate: float,
            latency: float, count: int, fps: float, seed: int, codec_name: str, ref_spp: int, ref_spp_max: int,
            progress=None) -> tuple[list[MotionRow], list[tuple[str, float, dict, np.ndarray]]]:
    """Rows for every method and magnification over `count` frames of the path `cameras` (one per
    display frame at fps), and (title, scale, images, reference) for one frame's image grids.
    The page must show view.scene at view's size (quality.open_view)."""
    shown = timeline(len(cameras), fps, rate, latency, count)
    if not shown:
        raise ValueError(f"a {len(cameras) / fps:.2f} s path ends before the first sample arrives ({latency:g} s)")
    count_samples = max(s.newer for s in shown) + 1
    poses = [cameras[pose_frame(k, rate, fps)] for k in range(count_samples)]
    predicted = [predicted_pose(cameras, k, rate, fps, latency) for k in range(count_samples)]
    streams = {scale: srssis_streams(sampler, view, poses, scale, spp, seed, rate, codec_name, predicted) for scale in scales}
    natives, native_images = pixel_stream(sampler, view, poses, spp, seed, rate, codec_name)
    if progress:
        progress("samples")
    page.evaluate("(o) => window.srssis.setOptions(o)", {"history": False})  # the rows without it
    replayed = {}
    with_history = {PREDICTED: HISTORY, PREDICTED_SUN: HISTORY_SUN}
    for scale in scales:
        page.evaluate("(o) => window.srssis.setOptions(o)", {"scale": scale, "msaa": True, "interpolate": True})
        for stream, method in with_history.items():
            if stream in streams[scale]:
                replayed[method, scale] = history_images(page, cameras, view, shown, streams[scale][stream][1], rate, latency, fps)
    keys = [(m, s) for s in scales for m in [*streams[s], *(h for (h, sc) in replayed if sc == s)]] + [(PIXEL, 1.0)]
    tallies = {key: Tally.empty() for key in keys}
    refs, grids = [], []
    for s in shown:
        present = replace(view, pose=f"t = {s.time:.3f} s", camera=cameras[s.frame].with_aspect(view.width / view.height))
        page.evaluate("(c) => window.srssis.setCamera(c)", present.camera.model_dump())
        images, masks = {}, {}
        buffers = None
        for scale in scales:
            page.evaluate("(o) => window.srssis.setOptions(o)", {"scale": scale, "msaa": True, "interpolate": True})
            for method, (samples, messages) in streams[scale].items():
                picks = [k for k in (s.older, s.newer) if k is not None]
                images[method, scale] = show_samples(page, view.scene, [messages[k] for k in picks], alpha=s.alpha)
            if buffers is None:
                buffers = view_buffers(page)  # the display's G-buffer at this pose (any scale's)
            masks[RAW, scale] = shown_masks(buffers, streams[scale][RAW][0], s)
            masks[PREDICTED, scale] = shown_masks(buffers, streams[scale][PREDICTED][0], s)
            if PREDICTED_SUN in streams[scale]:
                masks[PREDICTED_SUN, scale] = masks[PREDICTED, scale]  # the same poses
            for method, sc in replayed:
                if sc == scale:
                    images[method, scale], masks[method, scale] = replayed[method, scale][s.frame], masks[PREDICTED, scale]
        images[PIXEL, 1.0] = native_images[s.newer]
        masks[PIXEL, 1.0] = (*seen_masks(buffers, geometry_frame(natives[s.newer])), None)  # it shows one frame
        best = lambda ref: max(psnr(image, ref) for image in images.values())  # noqa: E731
        ref, noise = adequate_reference(present, ref_spp, ref_spp_max, best, sampler=sampler)
        refs.append(noise)
        for (method, scale), image in images.items():
            tallies[method, scale].add(image, ref, *masks.get((method, scale), masks.get((RAW, scale))))
        if s is shown[-1]:
            for scale in scales:
                shown_images = {m: images[m, sc] for m, sc in images if sc in (scale, 1.0)}
                grids.append((f"{view.scene}, moving, t = {s.time:.2f} s, ×{scale:g}", scale, shown_images, ref))
        if progress:
            progress(s.time)
    lags = [s.time - pose_frame(s.newer, rate, fps) / fps for s in shown]
    rows = []
    for (method, scale), tally in tallies.items():
        w, h = (view.width, view.height) if method == PIXEL else _size(view.width, view.height, scale)
        worst = int(np.argmin(tally.psnrs))
        rows.append(MotionRow(scene=view.scene, method=method, scale=scale, width=view.width, height=view.height,
                              sample_width=w, sample_height=h, spp=spp, rate=rate, latency_ms=1000 * latency, fps=fps,
                              frames=len(shown), psnr_mean=float(np.mean(tally.psnrs)), psnr_worst=tally.psnrs[worst],
                              worst_time_s=shown[worst].time, psnr_seen=tally.pooled(SEEN), psnr_unseen=tally.pooled(UNSEEN),
                              seen_fraction=tally.fraction(SEEN), psnr_unseen_by_both=tally.pooled(UNSEEN_BY_BOTH),
                              unseen_by_both_fraction=tally.fraction(UNSEEN_BY_BOTH), psnr_both_filled=float(np.mean(tally.filled)),
                              lag_ms=1000 * float(np.mean(lags)),
                              frame_psnr=list(tally.psnrs), frame_times_s=[x.time for x in shown],
                              ceiling=min(n["ceiling"] for n in refs), ref_spp=max(n["spp"] for n in refs),
                              margin_met=all(n["margin_met"] for n in refs)))
    return rows, grids
