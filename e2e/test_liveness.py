"""How long a live session lives, with real Chromium against a server of its own (whose log says
when and why each session closed): it survives its page's main thread blocked for 9 s, because
the transport (ICE checks, RTCP reports) is what shows the peer is there; it is released within
10 s of its browser being killed, of never being answered, or of never sending a pose; and
hostile data-channel messages are answered with errors while it goes on delivering frames."""

import json
import os
import queue
import re
import signal
import threading
import time
import urllib.request
from pathlib import Path

import pytest

from srssis.bench.harness import CHROMIUM, CHROMIUM_ARGS

QUERY = {"scene": "cornell", "width": 96, "height": 64, "scale": 4, "ui": 0, "auto": 0, "maxspp": 64}
RELEASED_WITHIN_S = 10.0


@pytest.fixture(scope="module")
def own_server(tmp_path_factory):
    from srssis.bench.harness import running_server

    log = tmp_path_factory.mktemp("liveness") / "serve.log"
    with running_server(log) as url:
        yield url, log


def _connect(page, url, **query) -> str:
    page.goto(f"{url}/?" + "&".join(f"{k}={v}" for k, v in {**QUERY, **query}.items()))
    page.evaluate("() => window.srssis.ready")
    page.evaluate("() => window.srssis.connect()")
    _wait(page, lambda s: s["framesMatched"] >= 1, what="a first frame")
    return page.evaluate("() => window.srssis.app.live.session")


def _wait(page, predicate, timeout=60, what="condition"):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        stats = page.evaluate("() => window.srssis.stats")
        if predicate(stats):
            return stats
        time.sleep(0.2)
    raise AssertionError(f"timed out waiting for {what}: {page.evaluate('() => window.srssis.stats')}")


def _closed(log: Path, session: str) -> str | None:
    """The server's log line saying why `session` closed, if it has."""
    lines = log.read_text(errors="replace").splitlines()
    closed = [line for line in lines if re.search(rf"session {session}\b.*(closing|closed)", line)]
    return "\n".join(closed) or None


def _released_after(log: Path, session: str, since: float, limit: float) -> float:
    while _closed(log, session) is None:
        waited = time.monotonic() - since
        assert waited < limit, f"session {session} still open {waited:.1f} s later"
        time.sleep(0.1)
    return time.monotonic() - since


def _move(page, dx: float) -> None:
    page.evaluate("(dx) => { const c = window.srssis.getCamera(); c.matrixWorld[12] += dx; window.srssis.setCamera(c); }", dx)


def test_a_page_whose_main_thread_is_blocked_for_9_s_keeps_its_session(browser, own_server):
    """Before, the server closed a session whose pings stopped for 8 s ("silent for 8 s"), and the
    page started again from 4 spp: tabs on a software GPU, with long tasks of 3.6-6.1 s, lost theirs."""
    url, log = own_server
    page = browser.new_page()
    try:
        session = _connect(page, url)
        page.evaluate("() => { const end = performance.now() + 9000; while (performance.now() < end) {} }")
        time.sleep(1.0)
        assert _closed(log, session) is None
        assert page.evaluate("() => window.srssis.app.live && window.srssis.app.live.session") == session
        before = page.evaluate("() => window.srssis.stats.framesReceived")
        _move(page, 0.2)
        _wait(page, lambda s: s["framesReceived"] > before, timeout=30, what="frames after the block")
        assert _closed(log, session) is None and page.evaluate("() => window.srssis.app.live.session") == session
    finally:
        page.close()


def _separate_browser(url: str, profile: Path, report: queue.Queue, done: threading.Event) -> None:
    """A Chromium of its own (Playwright in this thread), connected, until it is killed."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        context = pw.chromium.launch_persistent_context(str(profile), executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
        try:
            report.put(_connect(context.new_page(), url))
        except Exception as exc:  # noqa: BLE001 - handed to the test
            report.put(exc)
        done.wait(120)
        try:
            context.close()
        except Exception:  # noqa: BLE001 - its browser was killed
            pass


def _browser_pids(profile: Path) -> list[int]:
    """The processes of the Chromium started with this (unique) profile folder."""
    pids = []
    for entry in os.listdir("/proc"):
        try:
            if entry.isdigit() and str(profile).encode() in Path(f"/proc/{entry}/cmdline").read_bytes():
                pids.append(int(entry))
        except OSError:
            pass
    return pids


def test_a_killed_browser_releases_its_session_within_10_s(own_server, tmp_path):
    url, log = own_server
    profile, report, done = tmp_path / "killed-profile", queue.Queue(), threading.Event()
    thread = threading.Thread(target=_separate_browser, args=(url, profile, report, done), daemon=True)
    thread.start()
    try:
        session = report.get(timeout=120)
        if isinstance(session, Exception):
            raise session
        time.sleep(2.0)  # a session well under way
        pids = _browser_pids(profile)
        assert pids
        for pid in pids:  # every process of that browser at once: nothing says goodbye
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        killed = time.monotonic()
        released = _released_after(log, session, killed, limit=30)
        print(f"released {released:.1f} s after the kill: {_closed(log, session)}")
        assert released <= RELEASED_WITHIN_S
    finally:
        done.set()
        thread.join(timeout=30)


def test_a_closed_tab_releases_its_session_within_10_s(browser, own_server):
    url, log = own_server
    page = browser.new_page()
    session = _connect(page, url)
    page.close()
    released = _released_after(log, session, time.monotonic(), limit=30)
    print(f"released {released:.1f} s after its tab closed")
    assert released <= RELEASED_WITHIN_S


def _post(url: str, body: dict) -> dict:
    req = urllib.request.Request(url, data=json.dumps(body).encode(), headers={"Content-Type": "application/json"}, method="POST")
    with urllib.request.urlopen(req, timeout=30) as r:
        return json.loads(r.read())


def test_an_unanswered_session_is_released_within_10_s(own_server):
    """Before, it held its slot for 30 s: 8 such requests every 30 s kept everyone out."""
    url, log = own_server
    offer = _post(url + "/api/session", {"scene": "cornell", "width": 64, "height": 64})
    opened = time.monotonic()
    released = _released_after(log, offer["session"], opened, limit=25)
    print(f"unanswered session released after {released:.1f} s")
    assert released <= RELEASED_WITHIN_S + 1.0


def test_a_session_that_sends_no_pose_is_released_within_10_s(browser, own_server):
    """The page connects (its channel opens, its pings go on) but never sends a pose."""
    url, log = own_server
    page = browser.new_page()
    try:
        page.goto(f"{url}/?" + "&".join(f"{k}={v}" for k, v in QUERY.items()))
        page.evaluate("() => window.srssis.ready")
        page.evaluate("() => { window.srssis.app.sendPose = () => {}; }")
        session = page.evaluate("() => window.srssis.connect()")
        opened = time.monotonic()
        released = _released_after(log, session, opened, limit=25)
        print(f"session without a pose released after {released:.1f} s: {_closed(log, session)}")
        assert released <= RELEASED_WITHIN_S + 1.0
    finally:
        page.evaluate("() => window.srssis.disconnect()")
        page.close()


HOSTILE = {
    "type is a list": '{"type": []}',
    "type is an object": '{"type": {}}',
    "30000 nested [": "[" * 30000,
    "5000-digit seq": '{"type": "pose", "seq": ' + "7" * 5000 + ', "camera": {}}',
    "5000-digit number": '{"type": "options", "scale": ' + "1" * 5000 + "}",
}


def test_hostile_messages_are_answered_and_the_session_keeps_delivering_frames(browser, own_server):
    """Before, each of these raised inside aiortc's receive loop and ended the sender's session."""
    url, log = own_server
    page = browser.new_page()
    try:
        session = _connect(page, url)
        for text in HOSTILE.values():
            page.evaluate("(t) => window.srssis.sendRaw(t)", text)
        page.evaluate("() => window.srssis.app.live.channel.send(new Uint8Array([0xff, 0xfe, 0x00]))")  # binary
        _wait(page, lambda s: s["errors"] >= 2, timeout=30, what="error replies")
        time.sleep(1.5)
        before = page.evaluate("() => window.srssis.stats.framesReceived")
        _move(page, 0.3)
        _wait(page, lambda s: s["framesReceived"] > before, timeout=30, what="frames after the hostile messages")
        assert _closed(log, session) is None and page.evaluate("() => window.srssis.app.live.session") == session
        assert "Traceback" not in log.read_text(errors="replace")
    finally:
        page.close()
