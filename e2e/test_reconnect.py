"""Replacing a live session from the page: one session on the server afterwards, never a loop of
them (before the session controller ignored a replaced source's events, calling connect() while
connected started reconnecting forever: 6 sessions in 10 s); and many sessions in a row, each
delivering its first frame promptly."""

import json
import time
import urllib.request

W, H, SCALE = 128, 96, 4


def _open_page(page, server):
    params = {"scene": "cornell", "width": W, "height": H, "scale": SCALE, "ui": 0, "auto": 0}
    page.goto(f"{server}/?" + "&".join(f"{k}={v}" for k, v in params.items()))
    page.evaluate("() => window.srssis.ready")


def _session_count(server) -> int:
    with urllib.request.urlopen(server + "/api/sessions", timeout=10) as r:
        listing = json.loads(r.read())
    return listing["count"] if isinstance(listing, dict) else len(listing)


def _frames(page) -> int:
    return page.evaluate("() => window.srssis.stats.framesMatched")


def _drawn(page) -> int:
    return page.evaluate("() => window.srssis.stats.framesDrawn")


def _wait(predicate, timeout, what):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return time.monotonic()
        time.sleep(0.1)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def test_connecting_ten_times_while_connected_leaves_one_session(page, server):
    _open_page(page, server)
    page.evaluate("() => window.srssis.connect()")
    _wait(lambda: _frames(page) >= 1, 30, "a first frame")
    for _ in range(10):
        page.evaluate("() => window.srssis.connect()")  # replaces the open session each time
    _wait(lambda: _frames(page) >= 1, 30, "a frame of the last session")
    _wait(lambda: _session_count(server) == 1, 15, "the replaced sessions to close")
    time.sleep(5)  # past the 2 s reopen delay of a replaced source's late "closed": nothing reopens
    assert _session_count(server) == 1
    before = _frames(page)
    page.evaluate("(s) => window.srssis.setCamera({...window.srssis.getCamera(), fov: s})", 45)
    _wait(lambda: _frames(page) > before, 20, "frames to flow after the move")
    page.evaluate("() => window.srssis.disconnect()")
    _wait(lambda: _session_count(server) == 0, 15, "the last session to close")


# What Chromium's WebRTC stack and the video element say of the current session: which layer holds
# a first frame back (packets, decoding, keyframes asked for, the video element), for a late one.
_DIAGNOSIS = """async () => {
  const s = window.srssis.app.live;
  const app = window.srssis.app;
  const out = { session: s?.session, state: s?.state, counts: s?.counts, posesSent: s?.poseSeq, channel: s?.channel?.readyState,
    looping: app.looping, lastPose: app.lastPose !== null, errors: app.session?.errors };
  if (s?.video) Object.assign(out, { ready: s.video.readyState, paused: s.video.paused, videoWidth: s.video.videoWidth });
  if (s?.pc) {
    out.connection = s.pc.connectionState;
    (await s.pc.getStats()).forEach((x) => {
      if (x.type === 'inbound-rtp' && x.kind === 'video') Object.assign(out, { packets: x.packetsReceived,
        decoded: x.framesDecoded, keyframes: x.keyFramesDecoded, pli: x.pliCount, nack: x.nackCount, lost: x.packetsLost });
    });
  }
  return out;
}"""


def test_fifty_sessions_in_a_row_each_deliver_a_frame_within_10_s(page, server):
    """Every session shows its first frame within 10 s of connect(). Found with the diagnosis
    below and the server's log line: in about 1 session in 40 under load, the page's first pose
    (sent as the channel opened: posesSent 1, no error) never reached the server's handler while
    its later pings did, so the server rendered nothing and closed it at 10 s ("no pose"); the
    page now repeats its pose with each ping until its first frame (sources/session-controller.js)."""
    _open_page(page, server)
    waits, late = [], []
    for i in range(50):
        started = time.monotonic()
        page.evaluate("() => window.srssis.connect()")
        diagnosis = None
        while _frames(page) < 1 and time.monotonic() - started < 30:
            if diagnosis is None and time.monotonic() - started > 8:
                diagnosis = page.evaluate(_DIAGNOSIS)
            time.sleep(0.1)
        waits.append(time.monotonic() - started)
        if waits[-1] > 10:
            late.append((i, round(waits[-1], 1), diagnosis))
    page.evaluate("() => window.srssis.disconnect()")
    _wait(lambda: _session_count(server) == 0, 15, "every session to close")
    print(f"first frame after connect(): median {sorted(waits)[25]:.2f} s, worst {max(waits):.2f} s")
    assert not late, json.dumps(late)


_DROP_NEXT_POSE = """() => { const ch = window.srssis.app.live.channel, send = ch.send.bind(ch);
  window.dropped = 0;
  ch.send = (text) => { if (!window.dropped && text.includes('"type":"pose"')) { window.dropped = 1; return; } send(text); }; }"""


def test_a_pose_lost_on_the_way_is_sent_again_until_a_frame_answers_it(page, server):
    """A pose that never reaches the server (dropped here on the page's side of the channel) is
    rendered anyway: the page sends its latest pose again with the next ping while no frame has
    answered it, so a camera that stops just after the lost pose is not left unrendered."""
    _open_page(page, server)
    page.evaluate("() => window.srssis.connect()")
    _wait(lambda: _frames(page) >= 1, 30, "the first frame")
    moved = page.evaluate("() => { const c = window.srssis.getCamera(); c.matrixWorld[12] += 0.3; return c; }")
    page.evaluate(_DROP_NEXT_POSE)
    t0 = page.evaluate("(c) => { const t0 = performance.now(); window.srssis.setCamera(c); return t0; }", moved)
    assert page.evaluate("() => window.dropped") == 1
    _wait(lambda: page.evaluate("(t0) => (window.srssis.app.lastFrameMessage?.pose_t ?? -1) >= t0", t0), 15,
          "a frame for the pose that was lost")
    page.evaluate("() => window.srssis.disconnect()")


def test_closing_the_tab_ends_its_session_at_once(browser, server):
    """A tab closed ends its session as it goes (pagehide: the owner's DELETE), so the session
    stops rendering then, not when the server notices its silence (the transport timeout, 10 s)."""
    _wait(lambda: _session_count(server) == 0, 20, "earlier sessions to close")
    page = browser.new_page()
    _open_page(page, server)
    page.evaluate("() => window.srssis.connect()")
    _wait(lambda: _frames(page) >= 1, 30, "the first frame")
    # A tab being looked at, its first sample on screen: Chromium 156 runs no pagehide in a tab
    # closed at the instant its first sample is applied (in each of 15 tries; the software GPU's
    # first draw with a sample is the suspect, not proven); 0.25 s or more later it ran in each
    # of 12. Such a tab is released by the transport's silence instead (6 s;
    # e2e/test_liveness.py, a killed browser).
    drawn = _drawn(page)
    _wait(lambda: _drawn(page) >= drawn + 2, 20, "the first sample's frames drawn")
    assert _session_count(server) == 1
    page.close()
    closed = time.monotonic()
    released = _wait(lambda: _session_count(server) == 0, 10, "the closed tab's session to end") - closed
    print(f"released {released:.2f} s after the tab closed")
    assert released < 2.0


# The page's first answer held past the server's answer_timeout_s (10 s), as a page whose main
# thread a heavy scene holds once did in CI (billiards: "no answer within 10 s", then the page's
# answer refused with 404 and no retry).
HOLD_FIRST_ANSWER = """(() => {
  const fetchNow = window.fetch.bind(window);
  let held = false;
  window.fetch = async (url, options) => {
    if (!held && String(url).endsWith('/answer')) {
      held = true;
      await new Promise((resolve) => setTimeout(resolve, 12000));
    }
    return fetchNow(url, options);
  };
})();"""


def test_an_offer_the_server_gave_up_before_the_answer_is_followed_by_a_new_session(page, server):
    page.add_init_script(HOLD_FIRST_ANSWER)
    _open_page(page, server)
    session = page.evaluate("() => window.srssis.connect()")  # resolves once a session is open
    stats = page.evaluate("() => window.srssis.stats")
    history = page.evaluate("() => window.srssis.status.history")
    assert session and stats["retries"] == 1 and stats["connection"] == "open", (stats, history)
    assert "retrying" in history, history
    _wait(lambda: _frames(page) >= 1, 30, "a frame of the new session")
    assert _session_count(server) == 1  # the first, given up, is gone
    page.evaluate("() => window.srssis.disconnect()")
    _wait(lambda: _session_count(server) == 0, 15, "the session to close")
