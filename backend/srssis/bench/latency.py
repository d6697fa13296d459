"""Latency (the paper's eq. 13): from a pose sent by the client to the first frame shown for it,
over a real WebRTC session on loopback, against what eq. 13 predicts from the same session: the
sampling interval Δ plus the server's render time (the frame's own render_ms; loopback adds almost
no network time)."""

from __future__ import annotations

import time

import numpy as np

from srssis.camera import Camera
from srssis.bench.client import open_client
from srssis.bench.rows import LatencyRow
from srssis.render.shapes import sample_camera

# A frame for a pose sent at or after t0 is on screen (robust to the page replacing its session).
SHOWN = """(t0) => { const a = window.srssis.app, m = a.lastFrameMessage;
  return m && m.pose_t != null && m.pose_t >= t0
    ? { latency: a.stats.latencyMs, rate: a.stats.sampleRate, render: a.stats.renderMs } : null; }"""
# What the page had when no frame came: the last frame's pose against the last pose sent, the counts.
SEEN = """(t0) => { const a = window.srssis.app, m = a.lastFrameMessage, s = window.srssis.stats;
  return { t0, waited_ms: performance.now() - t0, last_frame: m && { seq: m.seq, pose_seq: m.pose_seq, pose_t: m.pose_t, converged: m.converged },
           poses_sent: a.live?.poseSeq, session: a.live?.session, received: s.framesReceived, matched: s.framesMatched,
           dropped: s.framesDropped, connection: s.connection, status: window.srssis.status.state }; }"""
SET = "(c) => { const t0 = performance.now(); window.srssis.setCamera(c); return t0; }"


def _wait(page, script: str, arg=None, timeout: float = 60.0, seen: str | None = None):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = page.evaluate(script, arg)
        if value:
            return value
        time.sleep(0.05)
    said = f"; the page had {page.evaluate(seen, arg)}" if seen else ""
    raise TimeoutError(f"timed out waiting for {script[:60]}…{said}")


def new_views(start: Camera, cameras: list[Camera], width: int, height: int) -> list[Camera]:
    """The cameras that each show a view the previous one (first: `start`) does not. The server
    sends nothing for a pose whose view it has already converged (scheduler.Scheduler.next), so a
    repeated view has no latency to measure: timing it would wait for a frame that never comes."""
    views, last = [], sample_camera(start, width, height)
    for camera in cameras:
        view = sample_camera(camera, width, height)
        if view != last:
            views.append(camera)
        last = view
    return views


def measure(page, server: str, scene: str, width: int, height: int, scale: float, cameras: list[Camera],
            settle_s: float = 0.5, progress=None) -> LatencyRow:
    """One live session, opened at cameras[0]; each later camera that shows a new view is set in
    turn and held until the first frame for it is shown."""
    open_client(page, server, scene=scene, width=width, height=height, scale=scale, source="live")
    page.evaluate(SET, cameras[0].model_dump())
    cameras = new_views(cameras[0], cameras[1:], width, height)  # a view's aspect is the display's
    page.evaluate("() => window.srssis.connect()")
    _wait(page, "() => window.srssis.stats.framesMatched >= 2", timeout=90)
    latency, predicted, delta, render = [], [], [], []
    sessions = page.evaluate("() => window.srssis.app.live.session")
    try:
        for camera in cameras:
            shown = _wait(page, SHOWN, page.evaluate(SET, camera.model_dump()), seen=SEEN)
            if shown["latency"] is not None and shown["rate"]:
                latency.append(shown["latency"])
                delta.append(1000.0 / shown["rate"])
                render.append(shown["render"])
                predicted.append(delta[-1] + render[-1])
            time.sleep(settle_s)
            if progress:
                progress()
        replaced = page.evaluate("(s) => window.srssis.app.live?.session !== s", sessions)
    finally:
        page.evaluate("() => window.srssis.disconnect()")
    med = lambda v: float(np.median(v)) if v else float("nan")  # noqa: E731
    return LatencyRow(scene=scene, scale=scale, width=width, height=height, count=len(latency),
                      median_ms=med(latency), p90_ms=float(np.percentile(latency, 90)) if latency else float("nan"),
                      delta_ms=med(delta), render_ms=med(render), predicted_ms=med(predicted),
                      latencies_ms=[round(v, 1) for v in latency], session_replaced=bool(replaced))
