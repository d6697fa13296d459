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


def test_fifty_sessions_in_a_row_each_deliver_a_frame(page, server):
    """Every session shows a frame; nearly all within 10 s. Still open (issue 10): about 1 session
    in 15–50 connects, the server sends, and Chromium shows no frame until the page's 15 s
    first-frame timeout replaces it with a session that does (seen on a quiet machine too)."""
    _open_page(page, server)
    waits = []
    for i in range(50):
        started = time.monotonic()
        page.evaluate("() => window.srssis.connect()")
        shown = _wait(lambda: _frames(page) >= 1, 30, f"session {i}'s first frame (or its replacement's)")
        waits.append(shown - started)
    page.evaluate("() => window.srssis.disconnect()")
    _wait(lambda: _session_count(server) == 0, 15, "every session to close")
    late = [round(w, 1) for w in waits if w > 10]
    print(f"first frame after connect(): median {sorted(waits)[25]:.2f} s, worst {max(waits):.2f} s, over 10 s: {late}")
    assert len(late) <= 3, late
