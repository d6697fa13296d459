"""A stranger's attacks on a running server (issue 10), each beside a bystander: a Chromium page
whose live session keeps moving and counting frames. Every attack must be refused with the right
status and leave the bystander delivering frames, during and after it, at no less than half its
rate before. The stranger knows the bystander's session id (the worst case: the list no longer
shows ids) but not its token. Then the operator token: a server started with --token refuses a page
without it, with a clear error on the page, and serves one opened with ?token=."""

import json
import select
import socket
import time
import urllib.error
import urllib.request
from urllib.parse import urlsplit

import pytest

W, H, SCALE = 192, 144, 4
WINDOW_S = 3.0
SETTLE_S = 3.0  # seconds of the bystander's frames not judged, before the first window
JUNK = {"sdp": "v=0\r\ngarbage", "type": "answer"}
SESSION = {"scene": "cornell", "width": 64, "height": 64}


def _request(url, method="GET", body=None, token=None, headers=None):
    """(status, body bytes) of one request, whatever the status."""
    data = json.dumps(body).encode() if body is not None else None
    headers = {**({"Content-Type": "application/json"} if body is not None else {}),
               **({"Authorization": f"Bearer {token}"} if token else {}), **(headers or {})}
    try:
        with urllib.request.urlopen(urllib.request.Request(url, data=data, headers=headers, method=method), timeout=30) as r:
            return r.status, r.read()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.read()


def _open_page(page, server, **query):
    params = {"scene": "cornell", "width": W, "height": H, "scale": SCALE, "ui": 0, "auto": 0, "rate": 8, "maxspp": 64, **query}
    page.goto(f"{server}/?" + "&".join(f"{k}={v}" for k, v in params.items()))
    page.evaluate("() => window.srssis.ready")


def _connect(page, server, **query):
    _open_page(page, server, **query)
    page.evaluate("() => window.srssis.connect()")
    _until(lambda: page.evaluate("() => window.srssis.stats.framesMatched") >= 1, 60, "a first frame")
    return tuple(page.evaluate("() => [window.srssis.app.live.session, window.srssis.app.live.token]"))


def _until(predicate, timeout, what):
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.2)


class Bystander:
    """A viewer whose camera keeps moving (from here: a background tab's own timers are slowed),
    so its session keeps sampling; it counts the frames the server sends it (its owner may ask)."""

    def __init__(self, page, server):
        self.page, self.server = page, server
        self.session, self.token = _connect(page, server)
        self.k = 0

    def move(self):
        self.k += 1
        self.page.evaluate("(k) => { const c = window.srssis.getCamera(); c.matrixWorld[12] = 0.05 * Math.sin(k); window.srssis.setCamera(c); }", self.k)

    def frames_sent(self) -> int:
        status, body = _request(f"{self.server}/api/session/{self.session}", token=self.token)
        assert status == 200, f"the bystander's session is gone ({status})"
        return json.loads(body)["frames"]

    def received(self) -> int:
        return self.page.evaluate("() => window.srssis.stats.framesReceived")

    def rate(self, seconds=WINDOW_S, attack=None) -> float:
        """Frames per second sent to the bystander over `seconds`, moving it all along and running
        `attack()` over and over meanwhile; its page must receive frames in that time too."""
        start, received, t0 = self.frames_sent(), self.received(), time.monotonic()
        while time.monotonic() - t0 < seconds:
            self.move()
            if attack is not None:
                attack()
            time.sleep(0.1)
        rate = (self.frames_sent() - start) / (time.monotonic() - t0)
        assert self.received() > received, "the bystander's page received no frame"
        assert self.page.evaluate("() => [window.srssis.app.live?.session, window.srssis.stats.connection]") == [self.session, "open"]
        return rate

    def holds_up(self, attack) -> None:
        # settled first: just after the test before it (a page and a session of its own, closed),
        # the bystander's rate spiked (10.6-12.2 frames/s against 7-9), and a quiet "after" of 4.5
        # then read as below half of it (a clean-clone run)
        self.rate(SETTLE_S)
        before = self.rate()
        during = self.rate(attack=attack)
        after = self.rate()
        print(f"bystander: {before:.1f} frames/s before, {during:.1f} during, {after:.1f} after")
        assert before >= 1.0, before
        assert during >= 0.5 * before and after >= 0.5 * before, (before, during, after)


@pytest.fixture(scope="module")
def bystander(browser, server):
    page = browser.new_page()
    try:
        yield Bystander(page, server)
    finally:
        page.evaluate("() => window.srssis.disconnect()")  # its slot is free at once (the page's DELETE)
        page.close()


@pytest.fixture(scope="module")
def strangers_token(server):
    """A stranger with a session of their own: a real token, but for another session."""
    status, body = _request(f"{server}/api/session", "POST", SESSION)
    assert status == 200
    offer = json.loads(body)
    yield offer["token"]
    _request(f"{server}/api/session/{offer['session']}", "DELETE", token=offer["token"])


def _refused(status_and_body, expected):
    status, body = status_and_body
    assert status == expected, (status, body[:200])


def _tokens(strangers_token):
    """What a stranger may send: no token, a made-up one, their own session's: 401, 403, 403."""
    return [(None, 401), ("made-up-token", 403), (strangers_token, 403)]


def test_a_stranger_cannot_close_the_bystanders_session(bystander, server, strangers_token):
    url = f"{server}/api/session/{bystander.session}"
    bystander.holds_up(lambda: [_refused(_request(url, "DELETE", token=t), code) for t, code in _tokens(strangers_token)])


def test_a_strangers_junk_answer_does_not_close_the_bystanders_session(bystander, server, strangers_token):
    url = f"{server}/api/session/{bystander.session}/answer"
    bystander.holds_up(lambda: [_refused(_request(url, "POST", JUNK, token=t), code) for t, code in _tokens(strangers_token)])


def test_a_stranger_cannot_read_the_bystanders_frames(bystander, server, strangers_token):
    def attack():
        seq = bystander.page.evaluate("() => window.srssis.app.lastFrameMessage.seq")
        for t, code in _tokens(strangers_token):
            _refused(_request(f"{server}/api/session/{bystander.session}/frames/{seq}", token=t), code)

    bystander.holds_up(attack)
    seq = bystander.page.evaluate("() => window.srssis.app.lastFrameMessage.seq")
    status, png = _request(f"{server}/api/session/{bystander.session}/frames/{seq}", token=bystander.token)
    assert status in (200, 404) and (status == 404 or png[:4] == b"\x89PNG")  # the owner may (while the frame is kept)


def test_the_list_shows_no_ids(bystander, server):
    status, body = _request(f"{server}/api/sessions")
    assert status == 200 and bystander.session.encode() not in body and bystander.token.encode() not in body
    assert json.loads(body)["count"] >= 1


def test_answering_a_pending_session_first_does_not_lock_its_owner_out(bystander, browser, server, strangers_token):
    """The stranger answers the owner's new session the moment it exists, before the owner can."""
    owner = browser.new_page()
    replies = []

    def race(route):
        response = route.fetch()
        offer = response.json()
        for t, _ in _tokens(strangers_token):
            replies.append(_request(f"{server}/api/session/{offer['session']}/answer", "POST", JUNK, token=t)[0])
        route.fulfill(response=response)

    try:
        owner.route("**/api/session", race, times=1)
        _open_page(owner, server)
        owner.evaluate("() => { window.outcome = null; window.srssis.connect().then(() => { window.outcome = 'connected'; }, (e) => { window.outcome = e.message; }); }")

        def attack():
            assert replies in ([], [401, 403, 403]), replies
            assert owner.evaluate("() => window.outcome") in (None, "connected"), owner.evaluate("() => window.outcome")

        bystander.holds_up(attack)
        assert replies == [401, 403, 403]
        _until(lambda: owner.evaluate("() => window.outcome") is not None, 30, "the owner's connect() to end")
        assert owner.evaluate("() => window.outcome") == "connected"
        _until(lambda: owner.evaluate("() => window.srssis.stats.framesMatched") >= 1, 30, "the owner's first frame")
    finally:
        owner.close()


def _raw(server, head: bytes, body_chunks=(), wait_s=10.0) -> tuple[bytes, int]:
    """A request written by hand (headers, then chunks while the server has not answered): its
    reply (status line) and how many body bytes went out before the server answered."""
    parts = urlsplit(server)
    with socket.create_connection((parts.hostname, parts.port), timeout=wait_s) as sock:
        sock.sendall(head)
        sent = 0
        for chunk in body_chunks:
            if select.select([sock], [], [], 0)[0]:
                break  # it answered
            try:
                sock.sendall(chunk)
            except OSError:
                break  # it hung up
            sent += len(chunk)
            time.sleep(0.002)  # at a pace the server keeps up with: what it reads, not the socket buffers, counts
        select.select([sock], [], [], wait_s)
        try:
            reply = sock.recv(4096)
        except OSError:
            reply = b""
        return reply.split(b"\r\n", 1)[0], sent


def test_a_50_mb_body_is_refused_unread_and_an_unknown_host_refused(bystander, server):
    host = urlsplit(server).netloc.encode()

    def attack():
        declared = b"POST /api/sample HTTP/1.1\r\nHost: " + host + b"\r\nContent-Type: application/json\r\nContent-Length: 52428800\r\n\r\n"
        status, _ = _raw(server, declared)  # not one byte of the body sent: the answer comes anyway
        assert status.split(b" ")[1] == b"413", status
        chunked = b"POST /api/session HTTP/1.1\r\nHost: " + host + b"\r\nContent-Type: application/json\r\nTransfer-Encoding: chunked\r\n\r\n"
        chunk = b"10000\r\n" + b" " * 0x10000 + b"\r\n"  # 64 KiB chunks, 800 of them: 50 MiB
        status, sent = _raw(server, chunked, (chunk for _ in range(800)))
        assert status.split(b" ")[1] == b"413" and sent < 8 * 2**20, (status, sent)  # refused long before its end (50 MiB)
        rebound = _request(f"{server}/api/health", headers={"Host": "evil.example"})
        assert rebound[0] == 400, rebound

    bystander.holds_up(attack)


def test_a_server_with_an_operator_token_refuses_a_page_without_it(browser, tmp_path):
    from srssis.bench.harness import running_server

    secret = "operator-secret-for-the-test"
    with running_server(tmp_path / "serve.log", "--token", secret) as url:
        stranger = browser.new_page()
        try:
            for query, why in [({}, "needs its access token"), ({"token": "wrong"}, "wrong access token")]:
                _open_page(stranger, url, **query)
                error = stranger.evaluate("() => window.srssis.connect().then(() => null, (e) => e.message)")
                assert error and why in error, error
                assert why in stranger.locator("#status").text_content()  # on the page, not a hang
                error = stranger.evaluate("() => window.srssis.requestSample({spp: 1}).then(() => null, (e) => e.message)")
                assert error and why in error, error
            assert json.loads(_request(f"{url}/api/sessions")[1])["count"] == 0
            assert _request(f"{url}/api/sample", "POST", {"scene": "cornell"})[0] == 401
        finally:
            stranger.close()
        viewer = browser.new_page()
        try:
            session, token = _connect(viewer, url, token=secret)
            assert secret not in viewer.url and "token" not in viewer.url  # out of the address bar
            assert viewer.evaluate("() => window.srssis.requestSample({spp: 1}).then((m) => m.spp)") == 1
            assert _request(f"{url}/api/session/{session}", token=token)[0] == 200
            listed = json.loads(_request(f"{url}/api/sessions", token=secret)[1])
            assert [s["id"] for s in listed["sessions"]] == [session]
            viewer.evaluate("() => window.srssis.disconnect()")
            _until(lambda: json.loads(_request(f"{url}/api/sessions")[1])["count"] == 0, 15, "the session to be released")
        finally:
            viewer.close()
