"""Sampling where the camera will be (issue 13, item 3): the client's pose extrapolated from its
recent poses to the time the sample will be shown, with the camera's linear and angular velocity
and its zoom held constant (position: linearly; rotation: about the last turn's axis, at its rate;
the FOV: linearly, within MIN_FOV..MAX_FOV).

- Fewer than two poses, or a last pose older than `max_gap_ms` before the one before it (the camera
  rested, then moved again), or a horizon of 0: the last pose, exactly.
- The horizon is clamped to `max_horizon_ms`: past that, a guess is worse than the last pose.
- A shift under `MIN_SHIFT_M`, a turn under `MIN_TURN_DEG` and a zoom under `MIN_ZOOM_DEG` over
  the horizon: the last pose exactly. The page re-sends a camera its orbit controls re-derived
  (float noise, 1e-7), and a guess from that noise would be a new view to render, and then the
  exact pose once more.
- `fov_margin` (degrees of vertical FOV per degree the camera would turn in the horizon) widens
  the sample's FOV with the angular speed, up to `max_margin_deg`, so that a turn that slows or
  speeds up still lands inside the sample. 0 keeps the FOV as it is; `FOV_MARGIN` by default
  (docs/bench/history.md: +1.4 / +1.0 dB in cornell's motion table at x2 / x4, the other scenes
  within 0.24 dB).

Pure NumPy/SciPy on shared Camera states: the live session (srssis.serve.session.scheduler) and
the bench's motion table (srssis.bench.motion) use the same code. Times are the client's, in ms
(the pose messages' `t`).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from srssis.camera import Camera

MAX_GAP_MS = 250.0  # poses further apart than this are no motion to extrapolate
MAX_HORIZON_MS = 500.0
MAX_MARGIN_DEG = 30.0
FOV_MARGIN = 0.5  # degrees of FOV per degree turned over the horizon: a turn that changes still lands inside
MAX_FOV = 150.0  # a widened FOV at most this (shared/camera.schema.json: 1 < fov < 170)
MIN_FOV = 2.0  # a zoom's guess at least this
MIN_SHIFT_M = 1e-3
MIN_TURN_DEG = 0.05
MIN_ZOOM_DEG = 0.05
KEPT = 3


@dataclass(frozen=True)
class Motion:
    """The camera's velocity at its last pose: m/ms, a rotation vector in rad/ms (world frame) and
    degrees of vertical FOV per ms."""

    linear: np.ndarray
    angular: np.ndarray
    zoom: float = 0.0

    @property
    def turn_deg_per_ms(self) -> float:
        return math.degrees(float(np.linalg.norm(self.angular)))


STILL = Motion(np.zeros(3), np.zeros(3))


class PosePredictor:
    def __init__(self, max_gap_ms: float = MAX_GAP_MS, max_horizon_ms: float = MAX_HORIZON_MS,
                 fov_margin: float = FOV_MARGIN, max_margin_deg: float = MAX_MARGIN_DEG):
        self.max_gap_ms, self.max_horizon_ms = max_gap_ms, max_horizon_ms
        self.fov_margin, self.max_margin_deg = fov_margin, max_margin_deg
        self._poses: deque[tuple[float, Camera]] = deque(maxlen=KEPT)

    def add(self, t_ms: float | None, camera: Camera) -> None:
        """A pose the client sent at its time t_ms (None: no time, so no motion to measure)."""
        if t_ms is None or not math.isfinite(t_ms) or (self._poses and t_ms <= self._poses[-1][0]):
            self._poses.clear()  # no time, or time going back (another page's clock): start again
        self._poses.append((t_ms if t_ms is not None else 0.0, camera))

    @property
    def last(self) -> Camera | None:
        return self._poses[-1][1] if self._poses else None

    def motion(self) -> Motion:
        if len(self._poses) < 2:
            return STILL
        (t0, a), (t1, b) = self._poses[-2], self._poses[-1]
        dt = t1 - t0
        if not 0 < dt <= self.max_gap_ms:
            return STILL
        turn = Rotation.from_matrix(b.matrix[:3, :3] @ a.matrix[:3, :3].T).as_rotvec()
        return Motion((b.position - a.position) / dt, turn / dt, (b.fov - a.fov) / dt)

    def predict(self, horizon_ms: float) -> Camera | None:
        """The last pose moved on by `horizon_ms` of its motion (None before any pose)."""
        last = self.last
        if last is None:
            return None
        motion = self.motion()
        h = min(max(horizon_ms, 0.0), self.max_horizon_ms)
        if h == 0 or motion is STILL:
            return last
        if (np.linalg.norm(motion.linear) * h < MIN_SHIFT_M and motion.turn_deg_per_ms * h < MIN_TURN_DEG
                and abs(motion.zoom) * h < MIN_ZOOM_DEG):
            return last
        return extrapolate(last, motion, h, self.fov_margin, self.max_margin_deg)


def extrapolate(camera: Camera, motion: Motion, horizon_ms: float, fov_margin: float = 0.0,
                max_margin_deg: float = MAX_MARGIN_DEG) -> Camera:
    m = camera.matrix.copy()
    m[:3, :3] = Rotation.from_rotvec(motion.angular * horizon_ms).as_matrix() @ m[:3, :3]
    m[:3, 3] = m[:3, 3] + motion.linear * horizon_ms
    # the zoom's guess stays within MIN_FOV..MAX_FOV; a camera's own FOV outside them is kept
    zoomed = min(max(MAX_FOV, camera.fov), max(min(MIN_FOV, camera.fov), camera.fov + motion.zoom * horizon_ms))
    margin = min(max_margin_deg, fov_margin * motion.turn_deg_per_ms * horizon_ms)
    fov = max(zoomed, min(MAX_FOV, zoomed + margin))
    return camera.model_copy(update={"matrixWorld": m.T.ravel().tolist(), "fov": fov})
