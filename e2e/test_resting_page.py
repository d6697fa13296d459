"""A resting page draws no frames (issue 12): no new sample, no camera move, no option change, no
draw (window.srssis.stats.framesDrawn counts the frames drawn on the canvas). Still and live."""

import time

import pytest

from srssis.bench.client import open_client, sample_message, wait_for_quiet
from srssis.render.sampler import Sampler
from srssis.scene import registry
from srssis.scene.gltf import load_gltf
from srssis.serve.session.scheduler import SHOWN_WAIT_S

SCENE, W, H, SCALE = "cornell", 96, 72, 2


def _drawn(page) -> int:
    return page.evaluate("() => window.srssis.stats.framesDrawn")


def _rests(page, seconds=1.5) -> int:
    """Waits for the page to settle, then holds that it draws nothing for `seconds`."""
    time.sleep(0.3)
    before = _drawn(page)
    time.sleep(seconds)
    after = _drawn(page)
    assert after == before, f"{after - before} frames drawn at rest"
    return after


@pytest.mark.parametrize("ui", [0, 1])
def test_a_resting_page_draws_no_frames(page, server, ui):
    data = load_gltf(registry.builtin_path(SCENE))
    sample = Sampler(data).render(data.poses["default"].with_aspect(W / H), W // SCALE, H // SCALE, spp=4, seed=0)
    open_client(page, server, scene=SCENE, width=W, height=H, scale=SCALE, ui=ui)
    page.evaluate("(m) => window.srssis.loadSample(m)", sample_message(sample, SCENE))
    page.evaluate("() => window.srssis.renderFrame()")
    rested = _rests(page)
    assert rested >= 1
    camera = page.evaluate("() => window.srssis.getCamera()")
    camera["fov"] = camera["fov"] * 0.9
    page.evaluate("(c) => window.srssis.setCamera(c)", camera)  # a camera move: a frame, then rest
    page.evaluate("() => window.srssis.renderFrame()")
    moved = _rests(page)
    assert moved > rested
    page.evaluate("() => window.srssis.setOptions({outer: false})")  # an option change: the same
    page.evaluate("() => window.srssis.renderFrame()")
    assert _rests(page) > moved


def test_a_converged_live_session_draws_no_frames(page, server):
    """Once the session has refined its view to maxSpp (every jitter grid, each shown) it sends
    nothing new (only the last sample again, as a keyframe, now and then): after the
    interpolation's last interval the page rests."""
    open_client(page, server, scene=SCENE, width=W, height=H, scale=SCALE, maxspp=16)
    page.evaluate("() => window.srssis.connect()")
    deadline = time.monotonic() + 90
    # every jitter grid at maxSpp (the frame's converged flag; the first grid's 16 spp is not it)
    while not page.evaluate("() => window.srssis.app.lastFrameMessage?.converged"):
        assert time.monotonic() < deadline, f"not converged: {page.evaluate('() => window.srssis.stats')}"
        time.sleep(0.3)
    wait_for_quiet(page, SHOWN_WAIT_S + 2)  # and any grid the video skipped sent again, and shown
    interval = page.evaluate("() => window.srssis.app.viewStats.sampleInterval") or 0
    time.sleep(min(interval / 1000, 10))  # the interpolation toward the last sample ends
    _rests(page, seconds=5.0)  # several of the server's keyframe repeats
    page.evaluate("() => window.srssis.disconnect()")
