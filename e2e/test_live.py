"""Live collaborative rendering: Chromium and the server over WebRTC on loopback, real aiortc,
real H.264, real Mitsuba."""

import io
import json
import time
import urllib.error
import urllib.request

import numpy as np
import pytest
from PIL import Image

from srssis.stream import codec, layout
from stream_bounds import assert_decoded_close
from srssis.bench.client import floats, read_pixels, wait_for_quiet
from srssis.camera import Camera
from srssis.scene.gltf import load_gltf
from srssis.scene import registry
from srssis.serve.session.scheduler import SHOWN_WAIT_S

W, H, SCALE = 192, 144, 4


def _connect(page, server, scene="cornell", **query):
    params = {"scene": scene, "width": W, "height": H, "scale": SCALE, "ui": 0, "auto": 0, **query}
    page.goto(f"{server}/?" + "&".join(f"{k}={v}" for k, v in params.items()))
    page.evaluate("() => window.srssis.ready")
    page.evaluate("() => window.srssis.connect()")
    return page


def _stats(page):
    return page.evaluate("() => window.srssis.stats")


def _wait(page, predicate, timeout=60, what="condition"):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        stats = _stats(page)
        if predicate(stats):
            return stats
        time.sleep(0.2)
    raise AssertionError(f"timed out waiting for {what}: {_stats(page)}")


def _post(url, body, token=None):
    headers = {"Content-Type": "application/json", **({"Authorization": f"Bearer {token}"} if token else {})}
    req = urllib.request.Request(url, data=json.dumps(body).encode(), headers=headers, method="POST")
    try:
        with urllib.request.urlopen(req, timeout=30) as r:
            return r.status, json.loads(r.read() or b"null")
    except urllib.error.HTTPError as exc:
        return exc.code, json.loads(exc.read() or b"null")


def _owner(page) -> tuple[str, str]:
    """The page's live session: its id and the secret its owner (the page) holds."""
    return tuple(page.evaluate("() => [window.srssis.app.live.session, window.srssis.app.live.token]"))


def _get(url, token):
    """GET with a session's token (README "Security": a session's calls are its owner's)."""
    return urllib.request.urlopen(urllib.request.Request(url, headers={"Authorization": f"Bearer {token}"}), timeout=10)


def _state(server, session, token):
    """The session as the server sees it (frames sent, connection state); None once it is gone."""
    try:
        with _get(f"{server}/api/session/{session}", token) as r:
            return json.loads(r.read())
    except urllib.error.HTTPError as exc:
        if exc.code == 404:
            return None
        raise


def _newest_camera(page) -> Camera:
    return Camera(**page.evaluate("() => window.srssis.app.samples.newer.meta.camera"))


def test_frames_arrive_matched_and_follow_the_camera(page, server):
    _connect(page, server)
    first = _wait(page, lambda s: s["framesMatched"] >= 2, what="two matched frames")
    # one may await its metadata; one whose metadata came after the next frame is late (e2e/test_frame_matching.py)
    assert first["framesDropped"] == 0 and first["framesMatched"] + first["framesLate"] >= first["framesReceived"] - 1
    corner = load_gltf(registry.builtin_path("cornell")).poses["corner"]
    page.evaluate("(c) => window.srssis.setCamera(c)", corner.model_dump())
    before = _stats(page)["framesMatched"]
    _wait(page, lambda s: s["framesMatched"] >= before + 1 and s["latencyMs"] is not None, what="a frame after the move")
    # within a bounded number of samples, the newest sample is rendered from the new pose
    _wait(page, lambda s: np.allclose(_newest_camera(page).matrix, corner.matrix, atol=1e-6), timeout=30, what="the new pose")
    stats = _stats(page)
    assert stats["framesDropped"] == 0
    assert stats["kbps"] > 0 and stats["spp"] >= 1


@pytest.mark.parametrize("codec,tolerance", [("h264", 2), ("vp8", 3)])
def test_flat_colours_come_back_exact(page, server, codec, tolerance):
    """The colour test proper: flat patches of known sRGB bytes in every frame ((200, 100, 50) among
    them, which BT.601 against BT.709 reads as (209, 107, 46)), read back by the client from the
    very texture it decodes irradiance from."""
    _connect(page, server, codec=codec, maxspp=32)
    stats = _wait(page, lambda s: s["framesMatched"] >= 2 and s["colourError"] is not None, what="frames")
    print(f"{codec}: calibration colour error {stats['colourError']} levels")
    assert stats["colourError"] <= tolerance, stats["colourError"]


def test_decoded_irradiance_equals_what_the_server_sent(page, server):
    """The H.264 colour test: the bytes that went into the server's encoder against what the client
    decoded from the video, read back through the same decode path."""
    _connect(page, server, maxspp=128)
    _wait(page, lambda s: s["spp"] >= 64, what="a well-sampled frame")  # less Monte Carlo noise for 4:2:0 to smear
    # one task in the page: the newest sample and the message it came with, from the same frame
    got = page.evaluate("() => ({b: window.srssis.readSampleBuffers('newer'), seq: window.srssis.app.lastFrameMessage.seq, id: window.srssis.app.live.session, token: window.srssis.app.live.token})")
    irr, meta = floats(got["b"]["irradiance"], got["b"]["width"], got["b"]["height"]), got["b"]["meta"]
    with _get(f"{server}/api/session/{got['id']}/frames/{got['seq']}", got["token"]) as r:
        picture = np.asarray(Image.open(io.BytesIO(r.read())).convert("RGB"))
    assert meta["layout"] == layout.stream_layout() == layout.PLANAR
    sent = layout.from_video(picture, meta["width"], meta["height"], meta["layout"]).astype(float)
    mapping = codec.Mapping(imax=meta["imax"], a=meta["a"], b=meta["b"])
    received = codec.encode_continuous(np.flipud(irr[..., :3]), mapping)  # back to bytes, rows down
    assert_decoded_close(received, sent)


def test_a_still_camera_converges_then_the_stream_goes_quiet(page, server):
    """At rest the server refines the view in its cycle of jittered grids (k x k at x k), each up to
    maxspp, and says so once all have converged; then nothing more comes."""
    _connect(page, server, maxspp=32)
    _wait(page, lambda s: page.evaluate("() => window.srssis.status.state") == "converged", timeout=120, what="convergence")
    stats = _stats(page)
    sent = _state(server, *_owner(page))["frames"]  # the server's count: the page may skip a frame that a newer one overtook
    assert stats["spp"] >= 32 and sent >= 1 + round(SCALE) ** 2  # the first sample, then every grid
    stats = wait_for_quiet(page, SHOWN_WAIT_S + 2)  # any grid the video skipped goes again, once the cycle is done
    time.sleep(2.0)
    assert _stats(page)["samplesReceived"] == stats["samplesReceived"]  # quiet: the last frame again as a keyframe at most
    page.evaluate("""() => { const c = window.srssis.getCamera(); c.matrixWorld[12] += 0.2; window.srssis.setCamera(c); }""")
    _wait(page, lambda s: s["samplesReceived"] > stats["samplesReceived"], what="the stream to resume")


def test_four_clients_share_the_server_fairly(browser, server):
    pages = [browser.new_page() for _ in range(4)]
    try:
        for p in pages:
            _connect(p, server, rate=8)
        for p in pages:
            _wait(p, lambda s: s["framesMatched"] >= 1, what="a first frame")
        owners = [_owner(p) for p in pages]
        ids = [session for session, _ in owners]
        sent = lambda: {session: _state(server, session, token)["frames"] for session, token in owners}
        start = sent()
        t_end = time.monotonic() + 12
        k = 0
        while time.monotonic() < t_end:  # keep every camera moving, so every session keeps sampling
            k += 1
            for i, p in enumerate(pages):
                p.evaluate("([i, k]) => { const c = window.srssis.getCamera(); c.matrixWorld[12] = 0.03 * Math.sin(k + i); window.srssis.setCamera(c); }", [i, k])
            time.sleep(0.3)
        end = sent()  # frames the server sent each session: hidden tabs decode lazily, the server is what is judged
        counts = [end[i] - start[i] for i in ids]
        assert min(counts) > 0, counts
        fair = sum(counts) / len(counts)
        assert all(abs(c - fair) <= 0.25 * fair + 1 for c in counts), counts
    finally:
        for p in pages:
            p.close()


FIRST_FRAMES = 8  # of the second tab, judged
FAIR_WITHIN = 2.5  # the ratio of the paths per pixel the two tabs add over them: it was 4 (20 against 5), and stayed so


# Every frame message of the page's session, as it arrives on the data channel (a background tab
# decodes its video lazily; its messages still come): [absolute ms, the frame's own spp].
_RECORD_FRAMES = """() => { const live = window.srssis.app.live, heard = live.onMessage; window.framesHeard = [];
  live.onMessage = (m) => { if (m.type === 'frame') window.framesHeard.push([m.meta.rendered_at, m.meta.frame_spp]); heard?.(m); }; }"""


def test_a_second_tab_gets_its_share_of_the_render_thread_from_its_first_frames(browser, server):
    """Two tabs on one scene, both moving: the second's first frames add about the paths per pixel
    of the first's rendered in the same seconds (frame_spp: a frame's own, refinement or not;
    rendered_at: the server's clock; by the pages' clocks of arrival, a just opened tab hears its
    first frames late, in a burst, and the first tab's window took in frames rendered before the
    second came, at its whole share: ratios up to 2.6, measured). Before, a
    new session started at 4 spp and each was timed with its wait for the other's render, so the
    split stayed where it began, near 20 against 5 (tests/unit/serve/test_scheduler.py)."""
    first, second = browser.new_page(), browser.new_page()
    try:
        _connect(first, server, rate=8, maxspp=4096)
        _wait(first, lambda s: s["framesMatched"] >= 4, what="the first tab's frames")
        first.evaluate(_RECORD_FRAMES)
        _connect(second, server, rate=8, maxspp=4096)
        _wait(second, lambda s: s["connection"] == "open", what="the second tab's session")
        second.evaluate(_RECORD_FRAMES)
        deadline, k = time.monotonic() + 60, 0
        while len(second.evaluate("() => window.framesHeard")) < FIRST_FRAMES and time.monotonic() < deadline:
            k += 1
            for i, p in enumerate((first, second)):
                p.evaluate("([i, k]) => { const c = window.srssis.getCamera(); c.matrixWorld[12] = 0.03 * Math.sin(k + i); window.srssis.setCamera(c); }", [i, k])
            time.sleep(0.1)
        seconds = second.evaluate("() => window.framesHeard")[:FIRST_FRAMES]
        assert len(seconds) == FIRST_FRAMES, seconds
        time.sleep(1.0)  # the first tab's frames of those seconds, heard
        # the same seconds for both: (the second's first frame, its last]
        firsts = [spp for t, spp in first.evaluate("() => window.framesHeard") if seconds[0][0] < t <= seconds[-1][0]]
        assert len(firsts) >= 3, (firsts, seconds)
        # Sums, not medians: on a loaded machine both fall to 1 spp within the window, the first a few
        # frames later (its cost is a median of its last renders), and medians of such runs were 3 to 1
        # for 25 paths against 18 (CI, stop 22).
        ratio = sum(firsts) / sum(spp for _, spp in seconds[1:])
        print(f"first tab {firsts}, second tab {[spp for _, spp in seconds[1:]]}: ratio {ratio:.2f}")
        assert 1 / FAIR_WITHIN <= ratio <= FAIR_WITHIN, (firsts, seconds)
    finally:
        first.close()
        second.close()


def test_hostile_messages_are_answered_and_the_session_survives(page, server):
    _connect(page, server, maxspp=16)
    _wait(page, lambda s: s["framesMatched"] >= 1, what="a frame")
    bad = ["not json", "[]", '{"type": "pose"}', '{"type": "pose", "seq": 1, "camera": {"fov": "wide"}}',
           '{"type": "pose", "seq": 2, "camera": {"matrixWorld": [1,0,0,0,0,1,0,0,0,0,1,0,0,1,3,1], "fov": NaN, "aspect": 1, "near": 0.1, "far": 10}}',
           '{"type": "options", "scale": 1e9}', '{"type": "teleport"}', "x" * 70000, '{"type": "shown", "seq": -1}',
           '{"type": "shown", "seq": 99999999999}']  # the last one valid: a frame never sent, shown
    for text in bad:
        page.evaluate("(t) => window.srssis.sendRaw(t)", text)
    page.evaluate("() => { for (let i = 0; i < 2000; i++) window.srssis.sendRaw('flood') }")
    errors = _wait(page, lambda s: s["errors"] >= 2, what="error replies")["errors"]
    time.sleep(1.5)  # a flood is ignored as a whole, valid poses in it too: move after it
    assert _stats(page)["errors"] < 40  # rate-limited, not one per message
    # the session still samples a new pose
    before = _stats(page)["framesReceived"]
    page.evaluate("""() => { const c = window.srssis.getCamera(); c.matrixWorld[12] += 0.3; window.srssis.setCamera(c); }""")
    _wait(page, lambda s: s["framesReceived"] > before, what="frames after the hostile messages")


def test_a_vanished_client_is_released_and_can_reconnect(browser, server):
    page = browser.new_page()
    _connect(page, server)
    _wait(page, lambda s: s["framesMatched"] >= 1, what="a frame")
    session, token = _owner(page)
    assert _state(server, session, token) is not None
    page.close()  # no goodbye: the peer connection just goes away
    deadline = time.monotonic() + 30
    while _state(server, session, token) is not None:
        assert time.monotonic() < deadline, "session not released"
        time.sleep(0.5)
    again = browser.new_page()
    try:
        _connect(again, server)
        _wait(again, lambda s: s["framesMatched"] >= 1, what="a frame after reconnecting")
    finally:
        again.close()


def test_pixel_streaming_mode_shows_the_streamed_radiance(page, server):
    """The paper's baseline: full-resolution tone-mapped radiance as video, shown as it is."""
    _connect(page, server, mode="pixel", maxspp=16)
    _wait(page, lambda s: s["spp"] >= 16, what="a converged pixel frame")
    session, token = _owner(page)
    seq = page.evaluate("() => window.srssis.app.lastFrameMessage.seq")
    meta = page.evaluate("() => window.srssis.app.lastFrameMessage.meta")
    assert (meta["width"], meta["height"], meta["mode"]) == (W, H, "pixel")  # native resolution
    page.evaluate("() => window.srssis.renderFrame()")
    shown = read_pixels(page)[..., :3].astype(float)
    with _get(f"{server}/api/session/{session}/frames/{seq}", token) as r:
        sent = np.asarray(Image.open(io.BytesIO(r.read())).convert("RGB")).astype(float)
    assert np.median(np.abs(shown - sent)) <= 2 and np.abs(shown - sent).mean() < 4


def test_a_frame_without_its_metadata_is_dropped_not_mismatched(page, server):
    """Lose every third frame's metadata on the way in: those frames must be counted as dropped and
    never shown, and every frame shown must be the one its metadata describes (its code says so)."""
    _connect(page, server, maxspp=512, rate=8)
    page.evaluate("""() => {
        const live = window.srssis.app.live, original = live.onChannelMessage.bind(live);
        window.lost = []; window.shown = [];
        live.onChannelMessage = (text) => {
            const m = JSON.parse(text);
            if (m.type === 'frame' && m.seq % 3 === 2) { window.lost.push(m.seq); return; }
            original(text);
        };
        const match = live.match.bind(live);  // seq: the code the frame's own pixels carry
        live.match = (seq) => {
            const message = match(seq);
            if (message) window.shown.push([seq, message.seq]);
            return message;
        };
    }""")
    _wait(page, lambda s: s["framesDropped"] >= 2, timeout=90, what="frames without metadata")
    lost, shown = page.evaluate("() => [window.lost, window.shown]")
    assert shown and all(code == seq for code, seq in shown)  # the pixels' own code names the metadata used
    assert not {seq for _, seq in shown} & set(lost)


def test_the_client_ignores_messages_outside_the_protocol(page, server):
    _connect(page, server, maxspp=16, jitter=0)  # one grid: at 16 spp the view is quiet (no newer sample comes)
    _wait(page, lambda s: s["spp"] >= 16, what="a resting, converged view")
    before = page.evaluate("() => window.srssis.app.samples.newer.meta")
    for text in ["nonsense", '{"type": "frame", "seq": 999}', '{"type": "teleport"}', '{"type": "frame", "meta": {}}']:
        page.evaluate("(t) => window.srssis.app.live.onChannelMessage(t)", text)
    assert page.evaluate("() => window.srssis.app.live.invalid") == 4
    assert page.evaluate("() => window.srssis.app.samples.newer.meta") == before


def test_server_shutdown_closes_every_peer(browser, tmp_path):
    from srssis.bench.harness import running_server

    pages = [browser.new_page() for _ in range(2)]
    try:
        with running_server(tmp_path / "serve.log") as url:
            for p in pages:
                _connect(p, url, maxspp=16)
                _wait(p, lambda s: s["framesMatched"] >= 1, what="a frame")
        # the server is gone: each page hears its peer close (and then tries to reconnect)
        for p in pages:
            _wait(p, lambda s: s["connection"] in ("closed", "failed", "disconnected", "connecting"), timeout=30, what="the peer to close")
        assert "closed" in (tmp_path / "serve.log").read_text()
    finally:
        for p in pages:
            p.close()


def test_vp8_sessions_work_too(page, server):
    _connect(page, server, codec="vp8", maxspp=16)
    _wait(page, lambda s: s["framesMatched"] >= 2, what="VP8 frames")
    assert _stats(page)["framesDropped"] == 0


def test_the_page_reconnects_after_its_session_drops(page, server):
    _connect(page, server)
    _wait(page, lambda s: s["framesMatched"] >= 1, what="a frame")
    first, token = _owner(page)
    req = urllib.request.Request(f"{server}/api/session/{first}", method="DELETE", headers={"Authorization": f"Bearer {token}"})
    assert urllib.request.urlopen(req, timeout=10).status == 204  # the server ends it (a restart, a fault)
    deadline = time.monotonic() + 30
    while page.evaluate("() => window.srssis.app.live && window.srssis.app.live.session") in (first, None):
        assert time.monotonic() < deadline, "no reconnection"
        time.sleep(0.3)
    _wait(page, lambda s: s["framesMatched"] >= 1 and s["connection"] == "open", what="frames on the new session")


@pytest.mark.parametrize(
    "body,status",
    [
        ({"scene": "nowhere", "width": 64, "height": 64}, 404),
        ({"scene": "cornell", "width": "wide", "height": 64}, 422),
        ({"scene": "cornell", "width": 64, "height": 64, "codec": "mjpeg"}, 422),
        ({"scene": "cornell", "width": 10**6, "height": 64}, 422),
        ({"scene": "cornell", "width": 64, "height": 64, "scale": float("nan")}, 422),
    ],
)
def test_bad_session_requests_are_refused(server, body, status):
    code, answer = _post(server + "/api/session", body)
    assert code == status and answer["detail"]


def test_a_bad_answer_is_400_and_sessions_beyond_the_limit_503(server_of_two):
    code, offer = _post(server_of_two + "/api/session", {"scene": "cornell", "width": 64, "height": 64})
    assert code == 200 and offer["type"] == "offer" and "m=video" in offer["sdp"]
    code, answer = _post(f"{server_of_two}/api/session/{offer['session']}/answer", {"sdp": "v=0\r\ngarbage", "type": "answer"}, offer["token"])
    assert code == 400 and answer["detail"]
    codes = [_post(server_of_two + "/api/session", {"scene": "cornell", "width": 64, "height": 64})[0] for _ in range(3)]
    assert codes[:2] == [200, 200] and codes[2] == 503
    assert _post(server_of_two + "/api/session/nope/answer", {"sdp": "x", "type": "answer"})[0] == 404
    with urllib.request.urlopen(server_of_two + "/api/health", timeout=10) as r:
        assert r.status == 200  # and it keeps serving
