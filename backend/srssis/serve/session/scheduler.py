"""A live session's sampling decisions, as plain code (no aiortc, no event loop): which pose to
render next, at what spp, whether to refine the last sample or start afresh, and when to go quiet.

- Poses are coalesced: only the latest (highest `seq`) matters.
- A new view (pose, sample size) is rendered with the spp that one frame can afford at the
  session's `target_rate`, from the measured cost per path (the median of the last renders:
  cost.RenderCost; `FIRST_SPP` before any measure), clamped to `MOVING_SPP_RANGE` and to `max_spp`.
- A resting view is refined in steps of that same budget up to `max_spp`, never beyond, so a new
  pose waits at most one frame's budget; once refined to `max_spp` it has converged and nothing
  more is sent, except the last frame again when the encoder's next frame must be a keyframe (a
  keyframe request at rest: the client needs a decodable frame).
- Options (scale, rate, max_spp, denoise, accumulate, predict) changed by the client start the view
  afresh; a sample whose render began before the change is sent, but not refined.
- Sessions share the render threads evenly: each plans for its `share` of one (the service's
  live_share: the threads split among the sessions active now) and is timed by its own render,
  not by the wait for the others'. Timed with the wait, the split was a neutral balance that stayed
  where it began: a second tab that started at 4 spp beside one at 20 stayed near 3 against 16
  (tests/unit/serve/test_scheduler.py).
- Sessions rendering the same scene, mode, denoiser and sample size share one cost model
  (CostMemory): a new session's first frame has its share's spp rather than `FIRST_SPP`, and
  sessions side by side plan the same spp (cost.py).
- With `jitter` (the default, irradiance only), a resting view is refined in a cycle of jittered
  sample grids (srssis.render.jitter: the k × k display pixels of a texel at magnification k),
  each its own progressive sample up to `max_spp`, visited fewest paths first: the client's
  display history (web/passes/HistoryPass.js) keeps every grid, so the resting image converges to
  full-resolution irradiance. It has converged once every grid of the cycle has `max_spp`: as
  many paths as native pixel streaming at `max_spp`. A grid's first sample is not accumulated
  onto another grid's (the reprojection would blur what the jitter resolves). Each new view (a
  moving camera's every sample) is jittered too, by the cycle's offsets in turn, as TAA jitters
  every frame, with its paths spread over the whole texel and accumulated as an unjittered one
  was: the history's hits in motion then land on every display pixel of a texel in turn (room,
  256², ×4, predicted + history: +0.17 dB; docs/bench/history.md). Such a sample is no grid of
  the resting cycle, which starts afresh once the camera rests.
- A page that says which frames it applied (`shown` messages) gets, once every grid has
  `max_spp`, each grid's last frame again that it has not shown within `SHOWN_WAIT_S` (or twice
  the longest delay it took lately), one at a time, up to `MAX_RESENDS` times a grid: a video
  that skips a frame the page could not keep up with would otherwise leave that grid's display
  pixels out of the history for good (a dotted pattern at rest, measured on SwiftShader: 11 of
  22 frames of a cheap 80 x 60 cycle skipped). A page that never says gets each frame once.
- With `predict` "linear" (the default), a new view is rendered where the camera will be when
  its sample is shown (srssis.predict): the last poses (and zoom) extrapolated by the time since
  the latest arrived, the render time and one sample interval, the FOV widened with the turn. A camera that sent no pose for `predict.MAX_GAP_MS` has
  stopped: its exact pose is rendered (and refined), not a guess past it.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass
from typing import Callable

import numpy as np

from srssis.camera import Camera
from srssis.predict import PosePredictor
from srssis.render import jitter
from srssis.render.shapes import sample_camera
from srssis.serve.session.cost import RenderCost
from srssis.serve.protocol import OptionsMessage, PoseMessage, ShownMessage

MOVING_SPP_RANGE = (1, 64)
FIRST_SPP = 4  # before the first render has been measured
CHANGEABLE_OPTIONS = ("scale", "target_rate", "max_spp", "denoise", "accumulate", "predict", "jitter", "sun")
NO_JITTER = (0.0, 0.0)
SHOWN_WAIT_S = 2.0  # a grid's frame not shown this long after it went goes again (the page's latency: ~1 s here)...
SHOWN_WAIT_MAX_S = 10.0  # ... or after twice the longest delay the page took to show one lately, up to this
MAX_RESENDS = 3  # a grid's frame sent again at most this often per view: a page that never shows one costs little


@dataclass(frozen=True)
class Render:
    """Render `camera` at width × height with `spp` more paths: refining `previous` (same view) or,
    where it is None, a fresh sample."""

    pose: PoseMessage
    camera: Camera
    width: int
    height: int
    spp: int
    previous: object | None = None
    options_version: int = 0  # the scheduler's options_version when it decided this
    grid: bool = False  # a resting view's jitter grid: its paths near the texel centre, accumulated onto no other grid's


@dataclass(frozen=True)
class Resend:
    """At rest, send a sample again: the last one when the next video frame must be a keyframe,
    or a jitter grid's that the page has not shown."""

    pose: PoseMessage
    sample: object


class Scheduler:
    """One session's sampling state: the latest pose, the last sample sent and the render cost
    (`cost`: a model shared with other sessions, else its own; `first_spp` until it has a cost);
    `share()`: the part of a render thread's time this session may plan for now."""

    def __init__(self, options, spp_range: tuple[int, int] = MOVING_SPP_RANGE, first_spp: int = FIRST_SPP,
                 cost: RenderCost | None = None, share: Callable[[], float] = lambda: 1.0,
                 clock: Callable[[], float] = time.monotonic):
        self.options = options  # SessionOptions: sample_size(), target_rate, max_spp, predict
        self.spp_range, self.first_spp, self.share, self.clock = spp_range, first_spp, share, clock
        self.predictor = PosePredictor()
        self.pose_arrived = 0.0  # when the latest pose came (clock)
        self.pose: PoseMessage | None = None
        self.sample = None  # the last sample sent (camera, width, height, spp)
        self.grids: dict[tuple[float, float], object] = {}  # the resting view's last sample of each jitter grid
        self.unshown: dict[tuple[float, float], tuple[int, float]] = {}  # grid: (its last frame's seq, when it went)
        self.resends: dict[tuple[float, float], int] = {}  # grid: times its last frame was sent again
        self.shows = False  # the page says which frames it applied (shown messages)
        self.shown_delays: deque[float] = deque(maxlen=8)  # seconds from sending to the page's shown, lately
        self.cost = cost if cost is not None else RenderCost()
        self.last_render_ms = 0.0
        self.last_spp = 0  # paths per pixel the last render added
        self.options_version = 0  # counts the options messages taken
        self.fresh_views = 0  # new views rendered: the next one's jitter is the cycle's next offset

    # --- what the client says ------------------------------------------------------------------
    def receive(self, message) -> bool:
        """Takes a parsed client message; True when it gives the sampler something new to do."""
        if isinstance(message, PoseMessage):
            if self.pose is None or message.seq >= self.pose.seq:  # coalesced: only the latest matters
                if self.pose is None or message.seq > self.pose.seq:  # (a pose sent again is no motion)
                    self.predictor.add(message.t, message.camera)
                    self.pose_arrived = self.clock()
                self.pose = message
                return True
            return False
        if isinstance(message, OptionsMessage):
            for key in CHANGEABLE_OPTIONS:
                value = getattr(message, key)
                if value is not None:
                    setattr(self.options, key, value)
            self.sample = None
            self.options_version += 1
            return True
        if isinstance(message, ShownMessage):
            self.shows = True
            shown = [g for g, (seq, _) in self.unshown.items() if seq == message.seq]
            for grid in shown:
                self.shown_delays.append(self.clock() - self.unshown.pop(grid)[1])
            return any(self.resends.get(g, 0) for g in shown)  # a frame sent again came: the next may go now
        return False  # a ping: the client is alive, nothing to render

    # --- the cost model ------------------------------------------------------------------------
    def budget_spp(self, pixels: int) -> int:
        """The spp one frame can afford at the target rate in this session's share of a render
        thread, from the measured cost. Moving or resting, no render takes much longer: a new pose
        waits at most one frame's budget."""
        if self.cost_ms_per_path is None:
            return self.first_spp
        budget_ms = 1000.0 / self.options.target_rate * self.share()
        spp = int(self.cost.paths_within(budget_ms) / pixels)
        return int(np.clip(spp, *self.spp_range))

    @property
    def cost_ms_per_path(self) -> float | None:
        return self.cost.per_path_ms

    def affordable_rate(self, pixels: int) -> float:
        """The samples per second this session's share affords at the fewest spp, at most its target:
        below the target when the workers are too busy (back-pressure: the session's rate goes down,
        no queue grows, as a session waits for each render before it asks for the next)."""
        if self.cost_ms_per_path is None:
            return float(self.options.target_rate)
        ms = self.cost.ms(pixels * self.spp_range[0]) / self.share()
        return min(float(self.options.target_rate), 1000.0 / ms)

    def measured(self, ms: float, spp: int, pixels: int) -> None:
        """A render of `spp` paths per pixel over `pixels` took `ms` (its own time, not the wait for
        its turn): the cost model learns it (cost.RenderCost)."""
        self.last_render_ms, self.last_spp = ms, spp
        self.cost.add(ms, spp * pixels)

    # --- the decision --------------------------------------------------------------------------
    def cycle(self) -> tuple[tuple[float, float], ...]:
        """The jitter grids a resting view is refined in; () without jitter."""
        if not (self.options.jitter and self.options.framer.streams_irradiance):
            return ()
        grids = jitter.sequence(jitter.cells(self.options.scale))
        return grids if len(grids) > 1 else ()

    def converged(self, sample) -> bool:
        cycle = self.cycle()
        if not cycle:
            return sample.spp >= self.options.max_spp
        return all(g in self.grids and self.grids[g].spp >= self.options.max_spp for g in cycle)

    def next(self, keyframe_due: bool = False) -> Render | Resend | None:
        """What to do now for the latest pose; None: nothing (no pose yet, or converged)."""
        pose = self.pose
        if pose is None:
            return None
        width, height = self.options.sample_size()
        camera = self.camera_to_render(pose).with_aspect(width / height)
        last = self.sample
        # the sample's camera is as rendered (clip planes snapped: srssis.render.shapes), so compare so
        same_view = (last is not None and (last.width, last.height) == (width, height)
                     and sample_camera(last.camera.with_jitter(NO_JITTER), width, height) == sample_camera(camera, width, height))
        if not same_view:
            self.grids, self.unshown, self.resends = {}, {}, {}
        if same_view and self.converged(last):
            lost = self._unshown_due()
            if lost is not None:
                return Resend(pose, self.grids[lost])
            return Resend(pose, last) if keyframe_due else None
        spp = self.budget_spp(width * height)
        if same_view and self.cycle():
            grid = min(self.cycle(), key=lambda g: self.grids[g].spp if g in self.grids else 0)  # fewest paths first, in cycle order
            previous = self.grids.get(grid)
            done = previous.spp if previous is not None else 0
            return Render(pose, camera.with_jitter(grid), width, height, min(spp, self.options.max_spp - done), previous=previous,
                          options_version=self.options_version, grid=True)
        if same_view:
            return Render(pose, camera, width, height, min(spp, self.options.max_spp - last.spp), previous=last,
                          options_version=self.options_version)
        return Render(pose, self._fresh_view_jitter(camera), width, height, min(spp, self.options.max_spp),
                      options_version=self.options_version)

    def _fresh_view_jitter(self, camera: Camera) -> Camera:
        """A new view's camera with the cycle's next offset, as TAA jitters every frame: a moving
        camera's texel centres then land on every display pixel a texel covers in turn, not where
        the motion happens to put them, and the display history keeps each landing."""
        if not self.cycle():
            return camera
        self.fresh_views += 1
        return camera.with_jitter(jitter.offset(self.fresh_views - 1, self.options.scale))

    def _waiting(self) -> dict[tuple[float, float], float]:
        """The cycle's grids whose last frame the page has not shown and may get again: when it went."""
        if not self.shows:
            return {}
        cycle = set(self.cycle())
        return {g: at for g, (_, at) in self.unshown.items() if g in cycle and self.resends.get(g, 0) < MAX_RESENDS}

    @property
    def shown_wait_s(self) -> float:
        """How long a frame may take to be shown before it goes again: a loaded page takes longer."""
        return min(max(SHOWN_WAIT_S, 2 * max(self.shown_delays, default=0.0)), SHOWN_WAIT_MAX_S)

    def _next_resend(self) -> tuple[tuple[float, float], float] | None:
        """The grid whose unshown frame goes again next, and when: SHOWN_WAIT_S after it went, the
        longest waiting first, one at a time (a frame sent again is awaited before the next goes:
        a burst of them was skipped again by the page that could not keep up)."""
        waiting = self._waiting()
        if not waiting:
            return None
        grid = min(waiting, key=waiting.get)
        wait = self.shown_wait_s
        awaited = [at for g, (_, at) in self.unshown.items() if self.resends.get(g, 0) and self.clock() - at < wait]
        return grid, max([waiting[grid], *awaited]) + wait

    def _unshown_due(self) -> tuple[float, float] | None:
        resend = self._next_resend()
        return resend[0] if resend is not None and self.clock() >= resend[1] else None

    def wake_in(self) -> float | None:
        """Seconds until a grid's unshown frame is due to go again (next() has it then); None: none waits."""
        resend = self._next_resend()
        return max(0.0, resend[1] - self.clock()) if resend is not None else None

    def camera_to_render(self, pose: PoseMessage) -> Camera:
        """The pose's camera, or, predicting, where it will be when this frame's sample is shown."""
        since_ms = 1000.0 * (self.clock() - self.pose_arrived)
        exact = pose.camera.with_jitter(NO_JITTER)  # the grid is the server's to move
        if self.options.predict != "linear" or since_ms > self.predictor.max_gap_ms:
            return exact
        horizon = since_ms + self.last_render_ms + 1000.0 / self.options.target_rate
        return (self.predictor.predict(horizon) or exact).with_jitter(NO_JITTER)

    def sent(self, sample, step: Render | Resend | None = None, seq: int | None = None) -> None:
        """`sample` went out (in frame `seq`): the next decision refines it (or moves on from it). One
        rendered for a Render decided before the options last changed is not refined: the view
        starts afresh."""
        stale = isinstance(step, Render) and step.options_version != self.options_version
        self.sample = None if stale else sample
        fresh_view = isinstance(step, Render) and step.previous is None and not step.grid  # its jitter is no grid's
        if not stale and not fresh_view:
            grid = tuple(sample.camera.jitter)
            self.grids[grid] = sample
            if seq is not None:
                self.unshown[grid] = (seq, self.clock())
            if isinstance(step, Resend):
                self.resends[grid] = self.resends.get(grid, 0) + 1
