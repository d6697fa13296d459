"""Resolution while moving (web/motion-resolution.js): a moving camera whose full frames are too
slow for the page's frame rate is drawn with fewer pixels, and the view is drawn whole again once
the camera rests; what the page then shows is the full-resolution image."""

import numpy as np
import pytest

from srssis.bench.client import open_client, read_pixels, sample_message
from srssis.render.sampler import Sampler
from srssis.scene import registry
from srssis.scene.gltf import load_gltf

SCENE, W, H, SCALE = "room", 240, 180, 2


def _turned(camera: dict, angle: float) -> dict:
    """The camera turned about its own up axis by `angle` radians."""
    m = np.array(camera["matrixWorld"], np.float64).reshape(4, 4).T  # column-major
    c, s = np.cos(angle), np.sin(angle)
    m[:3, :3] = m[:3, :3] @ np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return {**camera, "matrixWorld": m.T.reshape(-1).tolist()}


def _room_sample(seed: int) -> dict:
    data = load_gltf(registry.builtin_path(SCENE))
    sample = Sampler(data).render(data.poses["default"].with_aspect(W / H), W // SCALE, H // SCALE, spp=4, seed=seed)
    return sample_message(sample, SCENE)


@pytest.fixture
def loaded_room(page, server):
    def open_with(**query):
        open_client(page, server, scene=SCENE, width=W, height=H, scale=SCALE, **query)
        page.evaluate("(m) => window.srssis.loadSample(m)", _room_sample(0))
        page.evaluate("() => window.srssis.renderFrame()")
        return page.evaluate("() => window.srssis.getCamera()")
    return open_with


# After rest_ms the page draws the view whole: one SwiftShader frame, which a loaded machine
# stretches (a fixed 0.6 s wait failed beside a bench, 2 times in 6).
WHOLE = "() => window.srssis.stats.renderScale === 1"
WHOLE_WITHIN_MS = 15000


def _move(page, camera: dict, steps: int) -> list[float]:
    """Turns the camera a little per display frame; the render scale of each frame drawn."""
    scales = []
    for i in range(steps):
        page.evaluate("(c) => window.srssis.setCamera(c)", _turned(camera, 0.01 * (i + 1)))
        page.evaluate("() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)))")
        scales.append(page.evaluate("() => window.srssis.stats.renderScale"))
    return scales


def test_the_scale_fits_the_frame_time_within_its_bounds(page, server):
    open_client(page, server, scene="cornell", width=64, height=48)
    got = page.evaluate("""async () => {
        const { nextScale } = await import('/web/motion-resolution.js');
        const s = { minScale: 0.35, step: 0.05 };
        return [nextScale(800, 1, 200, s), nextScale(50, 1, 200, s), nextScale(200, 0.5, 200, s), nextScale(1e5, 1, 200, s)];
    }""")
    assert got[0] == pytest.approx(0.5)  # a quarter of the pixels for a quarter of the time
    assert got[1] == 1  # fast enough: never above the display's resolution
    assert got[2] == pytest.approx(0.5)  # measured at half scale: the same estimate of the full cost
    assert got[3] == pytest.approx(0.35)  # never below min_scale


def test_a_slow_moving_view_is_drawn_smaller_then_whole_at_rest(page, loaded_room):
    camera = loaded_room(motionfps=60)  # 16.7 ms a frame: beyond SwiftShader for this room
    scales = _move(page, camera, 12)
    assert min(scales) < 1, f"never drawn smaller: {scales}"
    page.wait_for_function(WHOLE, timeout=WHOLE_WITHIN_MS)  # rest_ms and the frame after it
    shown = read_pixels(page)
    page.evaluate("() => window.srssis.renderFrame()")  # the same camera, drawn whole on request
    whole = read_pixels(page)
    assert np.array_equal(shown, whole)
    assert shown[..., :3].mean() > 20  # a lit room, not an empty canvas


def test_motionfps_0_keeps_every_frame_whole(page, loaded_room):
    camera = loaded_room(motionfps=0)
    assert _move(page, camera, 8) == [1] * 8


MOVING_LOAD = """async ([cameras, sample]) => {
    let i = 0;  // the camera turns every 20 ms while the sample loads and after, as a user's drag does
    const timer = setInterval(() => { if (i < cameras.length) window.srssis.setCamera(cameras[i++]); }, 20);
    await window.srssis.loadSample(sample);
    const scales = [];
    while (i < cameras.length) {
        await new Promise((r) => requestAnimationFrame(r));
        scales.push(window.srssis.stats.renderScale);
    }
    clearInterval(timer);
    return [scales, window.srssis.readHistory().data];
}"""


def test_frames_drawn_smaller_leave_the_history_to_the_next_whole_frame(page, loaded_room):
    camera = loaded_room(motionfps=60)
    assert min(_move(page, camera, 6)) < 1
    before = page.evaluate("() => window.srssis.readHistory().data")
    turning = [_turned(camera, 0.07 + 0.005 * i) for i in range(60)]
    scales, moved = page.evaluate(MOVING_LOAD, [turning, _room_sample(1)])
    assert max(scales) < 1, f"a frame was drawn whole while moving: {scales}"
    assert moved == before  # the new sample not taken in by the smaller frames
    page.wait_for_function(WHOLE, timeout=WHOLE_WITHIN_MS)  # rest_ms and the whole frame after it
    assert page.evaluate("() => window.srssis.readHistory().data") != before
