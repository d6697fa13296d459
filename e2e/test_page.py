"""The page as a newcomer meets it (issue 15), in headless Chromium at 800×600: a status line that
goes connecting → first frame → refining → converged, errors in words (an unknown scene lists the
known ones as links, a bad query parameter falls back and says so), a busy server retried until it
takes the session, panel controls that act on the live session, a camera-less closed room opened
from inside and walked through, and the server's side pages (/docs offline, a favicon, the
inspector lit). Screenshots go to $SRSSIS_SCREENSHOTS (default: out/screenshots, for a person to look at)."""

import base64
import json
import os
import re
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from scene_fixtures import quad
from srssis.bench.harness import running_server
from srssis.paths import ROOT
from srssis.scene.builders.gltf_builder import GltfBuilder

SIZE = {"width": 800, "height": 600}
SMALL = {"width": 128, "height": 96, "maxspp": 16}  # a fixed canvas: quick renders on a busy CPU
ROOM = {"x": (-4, 4), "y": (0, 3), "z": (-3, 3)}  # the closed room's inside: 8 × 3 × 6 m


def _open(page, server, ready=True, **query):
    page.set_viewport_size(SIZE)
    page.goto(f"{server}/?" + "&".join(f"{k}={v}" for k, v in query.items()))
    if ready:
        page.evaluate("() => window.srssis.ready")


def _wait(page, predicate, timeout=60, what="it"):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        got = page.evaluate(predicate)
        if got:
            return got
        time.sleep(0.2)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}: {page.evaluate('() => window.srssis?.status')}")


def _meta(page):
    return page.evaluate("() => window.srssis.app.lastFrameMessage?.meta ?? null")


def _luminance(page) -> float:
    shot = page.evaluate("() => window.srssis.renderFrame().then(() => window.srssis.readPixels())")
    rgba = np.frombuffer(base64.b64decode(shot["data"]), np.uint8).reshape(shot["height"], shot["width"], 4)
    return float((rgba[..., :3] @ [0.2126, 0.7152, 0.0722]).mean())


def _screenshot(page, tmp_path, name):
    folder = Path(os.environ.get("SRSSIS_SCREENSHOTS", ROOT / "out" / "screenshots"))
    folder.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(folder / f"{name}.png"))


def _console_errors(page) -> list:
    errors = []
    page.on("console", lambda m: m.type == "error" and errors.append(m.text))
    return errors


def _api(server, path, method="GET", body=None, token=None):
    request = urllib.request.Request(server + path, method=method, data=json.dumps(body).encode() if body else None,
                                     headers={"Content-Type": "application/json", **({"Authorization": f"Bearer {token}"} if token else {})})
    with urllib.request.urlopen(request, timeout=30) as r:
        return json.loads(r.read() or b"null")


# The first converged view's mean luminance (8-bit) is above this: the scene is lit, not a black screen.
LIT = {"cornell": 40, "room": 70, "atrium": 65, "billiards": 50}  # about half of what was measured (64, 146, 132, 98)


@pytest.mark.parametrize("scene", list(LIT))
def test_a_first_visit_says_what_is_happening(page, server, tmp_path, scene):
    errors = _console_errors(page)
    # one grid (jitter=0): the k x k jittered grids at rest take k^2 times as long to converge (e2e/test_live.py);
    # the page's default rate, 4: at 30, as before, billiards took 77 s (a page draw per step of its
    # refinement, 1.1 M triangles on SwiftShader) against 57 s
    _open(page, server, scene=scene, rate=4, **{**SMALL, "maxspp": 48, "jitter": 0})
    _wait(page, "() => window.srssis.status.state === 'converged'", what="a converged view")
    status = page.evaluate("() => window.srssis.status")
    history = status["history"]
    after = history[2:]
    while after[:2] == ["retrying", "connecting"]:  # an offer the server gave up before a busy page answered
        after = after[2:]
    assert history[:2] == ["loading", "connecting"] and after[:2] == ["waiting", "first-frame"], history
    # then refining until converged; a fast server's second frame can converge with no refining between
    assert after[-1] == "converged" and set(after[2:-1]) <= {"refining"}, history
    assert re.match(r"converged: \d+ spp", status["text"]) and page.locator("#status").inner_text() == status["text"]
    lit = _luminance(page)
    print(f"{scene}: first view's mean luminance {lit:.1f}")
    assert lit > LIT[scene]
    _screenshot(page, tmp_path, f"first-visit-{scene}")
    if "retrying" in history:  # the expired offer's answer and release, logged by the browser as failed loads
        errors = [e for e in errors if "status of 404" not in e]
    assert not errors, errors


def test_an_unknown_scene_lists_the_known_ones_as_links(page, server, tmp_path):
    _open(page, server, ready=False, scene="doesnotexist", ui=0)
    page.wait_for_selector("#fatal:not([hidden]) a")
    links = page.locator("#fatal a").evaluate_all("(as) => as.map((a) => [a.textContent, a.getAttribute('href')])")
    assert [t for t, _ in links][:4] == ["cornell", "room", "atrium", "billiards"], links
    assert all(h.startswith("/?") and "ui=0" in h for _, h in links[:4]), links  # the other settings kept
    assert "no scene" in page.locator("#fatal").inner_text() and "doesnotexist" in page.locator("#status").inner_text()
    _screenshot(page, tmp_path, "unknown-scene")
    with page.expect_navigation():  # the link loads a new page: wait for it, not the old one's globals
        page.locator("#fatal a", has_text="cornell").click()
    page.wait_for_function("() => window.srssis !== undefined")
    page.evaluate("() => window.srssis.ready")
    assert page.evaluate("() => window.srssis.options.scene") == "cornell"


def test_bad_query_parameters_fall_back_and_say_so(page, server, tmp_path):
    _open(page, server, scene="cornell", scale="abc", view="bogus", mode="x", rate=0, maxspp=1e9, foo=1, **{k: v for k, v in SMALL.items() if k != "maxspp"})
    options = page.evaluate("() => window.srssis.options")
    assert (options["scale"], options["view"], options["mode"], options["targetRate"], options["maxSpp"]) == (2, "final", "srssis", 4, 65536)
    notice = page.locator("#notice").inner_text()
    for said in ('scale="abc" is not a number: using 2', 'view="bogus" is not one of', 'mode="x" is not one of srssis, pixel',
                 "rate=", "maxspp=", 'unknown parameter "foo"'):
        assert said in notice, (said, notice)
    _screenshot(page, tmp_path, "bad-parameters")
    _wait(page, "() => window.srssis.stats.framesMatched >= 1", what="a frame")
    assert _meta(page)["width"] == 64  # 128 / 2: the default magnification
    # magnification 7 is within shared/protocol.json's range (1 to 16): taken as it is, said nowhere
    _open(page, server, scene="cornell", scale=7, auto=0, ui=0)
    assert page.evaluate("() => window.srssis.options.scale") == 7 and page.evaluate("() => window.srssis.status.notice") == ""
    _open(page, server, scene="cornell", scale=20, auto=0, ui=0)
    assert page.evaluate("() => window.srssis.options.scale") == 16 and "scale=\"20\" is above 16: using 16" in page.locator("#notice").inner_text()


def test_a_busy_server_is_retried_until_it_takes_the_session(page, server_of_two, tmp_path):
    held = [_api(server_of_two, "/api/session", "POST", {"scene": "cornell", "width": 64, "height": 64})
            for _ in range(2 - _api(server_of_two, "/api/sessions")["count"])]
    try:
        _open(page, server_of_two, scene="cornell", ui=0, **SMALL)
        _wait(page, "() => window.srssis.status.state === 'retrying'", 20, "a retry")
        notice = page.evaluate("() => window.srssis.status.notice")
        assert "The server is busy" in notice and "tries again in" in notice and "{" not in notice, notice  # words, not JSON
        _screenshot(page, tmp_path, "busy-server")
    finally:
        for h in held:
            _api(server_of_two, f"/api/session/{h['session']}", "DELETE", token=h["token"])
    _wait(page, "() => window.srssis.stats.framesMatched >= 1", 60, "a frame once a slot is free")
    assert page.evaluate("() => window.srssis.stats.retries") >= 1
    assert "retrying" in page.evaluate("() => window.srssis.status.history")
    page.evaluate("() => window.srssis.disconnect()")  # its slot back at once: the fixture's server is shared
    deadline = time.monotonic() + 15
    while _api(server_of_two, "/api/sessions")["count"] and time.monotonic() < deadline:
        time.sleep(0.2)


def test_a_server_without_render_workers_is_said_in_words_until_one_is_back(page, server, tmp_path):
    """The server's no_workers error (what a session hears while every Ray worker is gone:
    tests/unit/serve/test_session_workers.py), as it reaches this page's channel: the status line and a
    notice say so, the session stays open; the next frame says a worker is back."""
    _open(page, server, scene="cornell", ui=0, **SMALL)
    page.evaluate("() => window.srssis.connect()")
    _wait(page, "() => window.srssis.app.lastFrameMessage?.converged", 60, "a converged view (no frame on its way)")
    said = "no render worker is available (worker 0: down); rendering resumes when one returns"
    page.evaluate("(m) => window.srssis.app.live.onChannelMessage(JSON.stringify({type: 'error', message: m, code: 'no_workers'}))", said)
    status = page.evaluate("() => window.srssis.status")
    assert status["state"] == "no-workers" and "no render worker" in status["text"], status
    assert said in status["notice"] and "goes on when a worker returns" in status["notice"], status
    assert page.evaluate("() => window.srssis.stats.connection") == "open"
    _screenshot(page, tmp_path, "no-render-workers")
    page.evaluate("() => { const c = window.srssis.getCamera(); c.matrixWorld[12] += 0.1; window.srssis.setCamera(c); }")
    _wait(page, "() => window.srssis.status.notice.includes('worker is back')", 30, "the notice that a worker is back")
    # the frame's metadata came first: the status line follows when its video frame is shown
    _wait(page, "() => ['refining', 'converged'].includes(window.srssis.status.state)", 30, "the status line of frames again")
    page.evaluate("() => window.srssis.disconnect()")


def _gui(page):
    gui = page.locator(".lil-gui.lil-root")
    if "closed" in (gui.get_attribute("class") or ""):
        gui.locator(".lil-title").first.click()  # collapsed on a small window: open it
    return gui


def test_the_panel_changes_the_live_session(page, server, tmp_path):
    _open(page, server, scene="cornell", scale=4, **SMALL)
    assert "closed" in page.locator(".lil-gui.lil-root").get_attribute("class")  # out of the way at 800×600
    assert not page.evaluate("() => document.getElementById('stats-panel').open")
    _wait(page, "() => window.srssis.app.lastFrameMessage?.meta.width === 32", what="a frame at magnification 4")
    first_session = page.evaluate("() => window.srssis.app.live.session")
    _gui(page).locator(".lil-controller", has_text="magnification").locator("select").select_option(label="2")
    _wait(page, "() => window.srssis.app.lastFrameMessage?.meta.width === 64", what="the stream's samples at magnification 2")
    assert page.evaluate("() => window.srssis.app.live.session") == first_session  # the same session, not a still or a new one
    assert page.evaluate("() => window.srssis.stats.predict") == "linear"  # the default
    _gui(page).locator(".lil-controller", has_text="predict the pose").locator("select").select_option("off")
    page.evaluate("() => { const c = window.srssis.getCamera(); c.matrixWorld[12] += 0.05; window.srssis.setCamera(c); }")
    _wait(page, "() => window.srssis.stats.predict === 'off'", what="the session sampling at the pose itself")
    assert page.evaluate("() => window.srssis.app.live.session") == first_session
    # the mode control follows connect({mode}), and pixel mode's stats say what it shows
    page.evaluate("() => window.srssis.connect({mode: 'pixel'})")
    assert _gui(page).locator(".lil-controller", has_text="mode (pixel").locator("select").input_value() == "pixel"
    _wait(page, "() => window.srssis.app.lastFrameMessage?.meta.mode === 'pixel' && window.srssis.app.pixelFrame", what="a pixel frame")
    page.locator("#stats-panel summary").click()
    page.evaluate("() => window.srssis.renderFrame()")
    text = page.locator("#stats").inner_text()
    assert text.startswith("128×96 pixel frame") and "age –" not in text, text
    _screenshot(page, tmp_path, "panel-pixel-mode")


def _closed_room(path: Path) -> Path:
    """A room of 8 × 3 × 6 m, walls facing in, an emissive ceiling panel and a lamp; no camera."""
    b = GltfBuilder()
    wall = b.add_material("wall", base_color=(0.7, 0.7, 0.65))
    floor = b.add_material("floor", base_color=(0.5, 0.35, 0.2))
    glow = b.add_material("panel", base_color=(0, 0, 0), emissive=(6.0, 6.0, 5.0))
    b.add_mesh("floor", *quad((-4, 0, 3), (8, 0, 0), (0, 0, -6)), material=floor)
    b.add_mesh("ceiling", *quad((-4, 3, -3), (8, 0, 0), (0, 0, 6)), material=wall)
    b.add_mesh("north", *quad((-4, 0, -3), (8, 0, 0), (0, 3, 0)), material=wall)
    b.add_mesh("south", *quad((4, 0, 3), (-8, 0, 0), (0, 3, 0)), material=wall)
    b.add_mesh("west", *quad((-4, 0, 3), (0, 0, -6), (0, 3, 0)), material=wall)
    b.add_mesh("east", *quad((4, 0, -3), (0, 0, 6), (0, 3, 0)), material=wall)
    b.add_mesh("panel", *quad((-1, 2.95, -1), (2, 0, 0), (0, 0, 2)), material=glow)
    b.add_point_light("lamp", (2, 2.2, 1), (1, 0.9, 0.8), 20.0)
    path.write_bytes(b.to_glb())
    return path


@pytest.fixture(scope="module")
def room_server(tmp_path_factory):
    folder = tmp_path_factory.mktemp("closed-room")
    with running_server(folder / "serve.log", "--scene", str(_closed_room(folder / "closed_room.glb"))) as url:
        yield url


def _position(page):
    return np.array(page.evaluate("() => window.srssis.getCamera().matrixWorld").__getitem__(slice(12, 15)))


def _inside(p) -> bool:
    return all(lo < v < hi for v, (lo, hi) in zip(p, ROOM.values()))


def test_a_closed_room_without_cameras_opens_inside_and_can_be_walked(page, room_server, tmp_path):
    errors = _console_errors(page)
    _open(page, room_server, scene="closed_room", **SMALL)
    start = _position(page)
    assert _inside(start) and abs(start[1] - 1.6) < 1e-3, start  # at eye height
    forward = -np.array(page.evaluate("() => window.srssis.getCamera().matrixWorld")[8:11])
    assert forward[0] > 0.95, forward  # along the longest free axis (x: 8 m)
    _wait(page, "() => window.srssis.status.state === 'converged'", what="a converged view")
    assert _luminance(page) > 30, "the room's inside, lit"
    _screenshot(page, tmp_path, "closed-room-first-view")
    # walk: W for a moment moves forward, through the room, sending the poses to the session
    page.evaluate("() => window.srssis.setNavigation('walk')")
    sent = page.evaluate("() => window.srssis.app.live.poseSeq")
    page.locator("#view").focus()
    page.keyboard.down("KeyW")
    time.sleep(1.0)
    page.keyboard.up("KeyW")
    moved = _position(page)
    assert moved[0] - start[0] > 0.3 and abs(moved[1] - start[1]) < 1e-6 and _inside(moved), (start, moved)
    assert page.evaluate("() => window.srssis.app.live.poseSeq") > sent + 2
    _wait(page, "() => window.srssis.status.state === 'converged'", what="the walked-to view, converged")
    _screenshot(page, tmp_path, "closed-room-walked")
    page.keyboard.press("KeyF")  # frame the scene: the first view again
    np.testing.assert_allclose(_position(page), start, atol=1e-4)
    assert not errors, errors


def test_the_side_pages_work_offline(page, server, tmp_path):
    errors = _console_errors(page)
    failed = []
    page.on("response", lambda r: r.status >= 400 and failed.append(f"{r.status} {r.url}"))
    page.goto(f"{server}/docs")
    assert page.locator(".op").count() >= 10 and "POST" in page.locator(".op", has_text="/api/session").first.inner_text()
    assert not re.search(r"""<(script|link|img)[^>]+(src|href)=["']?https?://""", page.content())  # nothing from a CDN
    assert page.request.get(f"{server}/favicon.ico").status == 200
    page.goto(f"{server}/web/inspect.html?scene=cornell&size=128")
    page.evaluate("async () => { await window.srssisInspect; }")
    shot = page.locator("#view").screenshot()
    from io import BytesIO

    from PIL import Image

    grey = np.asarray(Image.open(BytesIO(shot)).convert("L"), np.float64)
    assert grey.mean() > 40, grey.mean()  # lit by a sky and an ambient light: not black
    _screenshot(page, tmp_path, "inspect-cornell")
    assert not failed and not errors, (failed, errors)  # the favicon included


CASES = [  # query -> (what the options hold, what a problem line says; None: no problem)
    ("scale=7", {"scale": 7}, None),
    ("scale=0.5", {"scale": 1}, 'scale="0.5" is below 1: using 1'),
    ("scale=", {"scale": 2}, 'scale="" is not a number: using 2'),
    ("width=5&height=0", {"width": 16, "height": 0}, 'width="5" is below 16: using 16'),
    ("maxspp=12.6", {"maxSpp": 13}, 'maxspp="12.6" is rounded to 13: using 13'),
    ("rate=-1", {"targetRate": 4}, 'rate="-1" is not above 0: using 4'),
    ("codec=av1", {"codec": "h264"}, 'codec="av1" is not one of h264, vp8: using "h264"'),
    ("denoise=off&accumulate=no&msaa=maybe", {"denoise": "off", "accumulate": False, "msaa": True}, 'msaa="maybe" is not 0 or 1'),
    ("view=filter&mode=pixel&source=still", {"view": "filter", "mode": "pixel", "source": "still"}, None),
    ("predict=off", {"predict": "off"}, None),
    ("motionfps=0", {"motionFps": 0}, None),
    ("motionfps=100", {"motionFps": 60}, 'motionfps="100" is above 60: using 60'),
    ("predict=quadratic", {"predict": "linear"}, 'predict="quadratic" is not one of off, linear: using "linear"'),
]


def test_the_query_is_validated_in_one_place_against_shared(page, server):
    _open(page, server, ready=False, scene="cornell", auto=0, ui=0)
    for query, expected, problem in CASES:
        got = page.evaluate("""async (q) => {
            const { parseOptions } = await import('/web/options.js');
            const [c, p] = await Promise.all(['/shared/constants.json', '/shared/protocol.json'].map((u) => fetch(u).then((r) => r.json())));
            return parseOptions(c, p, 'cornell', '?' + q);
        }""", query)
        assert {k: got["options"][k] for k in expected} == expected, (query, got["options"])
        assert (problem is None and got["problems"] == []) or any(problem in line for line in got["problems"]), (query, got["problems"])
