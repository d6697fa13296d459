"""A live session's sampling decisions, as plain code (no aiortc, no event loop): which pose to
render next, at what spp, whether to refine the last sample or start afresh, and when to go quiet.

- Poses are coalesced: only the latest (highest `seq`) matters.
- A new view (pose, sample size) is rendered with the spp that one frame can afford at the
  session's `target_rate`, from the measured cost per path (`FIRST_SPP` before any measure),
  clamped to `MOVING_SPP_RANGE` and to `max_spp`.
- A resting view is refined in steps of that same budget up to `max_spp`, never beyond, so a new
  pose waits at most one frame's budget; once refined to `max_spp` it has converged and nothing
  more is sent, except the last frame again when the encoder's next frame must be a keyframe (a
  keyframe request at rest: the client needs a decodable frame).
- Options (scale, rate, max_spp, denoise, accumulate) changed by the client start the view
  afresh; a sample whose render began before the change is sent, but not refined.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from srssis.camera import Camera
from srssis.render.shapes import sample_camera
from srssis.serve.protocol import OptionsMessage, PoseMessage

MOVING_SPP_RANGE = (1, 64)
FIRST_SPP = 4  # before the first render has been measured
CHANGEABLE_OPTIONS = ("scale", "target_rate", "max_spp", "denoise", "accumulate")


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


@dataclass(frozen=True)
class Resend:
    """At rest, but the next video frame must be a keyframe: send the last sample again."""

    pose: PoseMessage
    sample: object


class Scheduler:
    """One session's sampling state: the latest pose, the last sample sent and the render cost."""

    def __init__(self, options, spp_range: tuple[int, int] = MOVING_SPP_RANGE, first_spp: int = FIRST_SPP):
        self.options = options  # SessionOptions: sample_size(), target_rate, max_spp
        self.spp_range, self.first_spp = spp_range, first_spp
        self.pose: PoseMessage | None = None
        self.sample = None  # the last sample sent (camera, width, height, spp)
        self.cost_ms_per_path: float | None = None
        self.last_render_ms = 0.0
        self.options_version = 0  # counts the options messages taken

    # --- what the client says ------------------------------------------------------------------
    def receive(self, message) -> bool:
        """Takes a parsed client message; True when it gives the sampler something new to do."""
        if isinstance(message, PoseMessage):
            if self.pose is None or message.seq >= self.pose.seq:  # coalesced: only the latest matters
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
        return False  # a ping: the client is alive, nothing to render

    # --- the cost model ------------------------------------------------------------------------
    def budget_spp(self, pixels: int) -> int:
        """The spp one frame can afford at the target rate, from the measured cost. Moving or
        resting, no render takes much longer: a new pose waits at most one frame's budget."""
        if self.cost_ms_per_path is None:
            return self.first_spp
        budget_ms = 1000.0 / self.options.target_rate
        spp = int(budget_ms / (self.cost_ms_per_path * pixels))
        return int(np.clip(spp, *self.spp_range))

    def measured(self, ms: float, spp: int, pixels: int) -> None:
        """A render of `spp` paths per pixel over `pixels` took `ms`: update the cost per path
        (the mean of the last measure and this one)."""
        self.last_render_ms = ms
        cost = ms / (spp * pixels)
        self.cost_ms_per_path = cost if self.cost_ms_per_path is None else 0.5 * (self.cost_ms_per_path + cost)

    # --- the decision --------------------------------------------------------------------------
    def converged(self, sample) -> bool:
        return sample.spp >= self.options.max_spp

    def next(self, keyframe_due: bool = False) -> Render | Resend | None:
        """What to do now for the latest pose; None: nothing (no pose yet, or converged)."""
        pose = self.pose
        if pose is None:
            return None
        width, height = self.options.sample_size()
        camera = pose.camera.with_aspect(width / height)
        last = self.sample
        # the sample's camera is as rendered (clip planes snapped: srssis.render.shapes), so compare so
        same_view = (last is not None and (last.width, last.height) == (width, height)
                     and sample_camera(last.camera, width, height) == sample_camera(camera, width, height))
        if same_view and self.converged(last):
            return Resend(pose, last) if keyframe_due else None
        spp = self.budget_spp(width * height)
        if same_view:
            return Render(pose, camera, width, height, min(spp, self.options.max_spp - last.spp), previous=last,
                          options_version=self.options_version)
        return Render(pose, camera, width, height, min(spp, self.options.max_spp), options_version=self.options_version)

    def sent(self, sample, step: Render | Resend | None = None) -> None:
        """`sample` went out: the next decision refines it (or moves on from it). One rendered for a
        Render decided before the options last changed is not refined: the view starts afresh."""
        stale = isinstance(step, Render) and step.options_version != self.options_version
        self.sample = None if stale else sample
