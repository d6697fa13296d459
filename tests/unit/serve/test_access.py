"""Who may do what (README "Security"), over HTTP with the real app: a session is its opener's
(answer, DELETE, state and frames need its token, and a stranger's attempt changes nothing), the
list has counts only, an operator token guards sessions and stills, the Host allowlist, CORS off
unless asked for, a body limit that refuses without reading, and error replies that quote little."""

import asyncio
import json
from functools import partial

import numpy as np
import pytest
from fastapi.testclient import TestClient

from srssis import cli
from srssis.serve import security
from srssis.serve.app import create_app
from srssis.serve.protocol import PROTOCOL
from srssis.serve.session import LiveSession

LOCAL = "http://127.0.0.1"
SESSION = {"scene": "cornell", "width": 64, "height": 64}
ANSWER = {"sdp": "v=0 fake answer", "type": "answer"}
JUNK = {"sdp": "garbage", "type": "answer"}
CAMERA = {"matrixWorld": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 1, 3, 1], "fov": 40, "aspect": 1, "near": 0.1, "far": 10}


class FakePeer:
    """A peer connection that takes any answer starting "v=0" and, like aiortc, raises on others."""

    def __init__(self, codec, on_open, on_message, on_keyframe, on_gone):
        self.connection_state, self.channel_state, self.answers = "new", "none", []

    async def offer(self) -> str:
        return "v=0 fake offer"

    async def accept(self, sdp: str) -> None:
        if not sdp.startswith("v=0"):
            raise ValueError("not an SDP")
        self.answers.append(sdp)
        self.connection_state = "connecting"

    def transport_count(self):
        return None

    def send(self, text) -> None:
        pass

    def push(self, packets) -> None:
        pass

    async def close(self) -> None:
        self.connection_state = "closed"


def _client(**kw) -> TestClient:
    app = create_app(**kw)
    app.state.sessions.session_factory = partial(LiveSession, peer_factory=FakePeer)
    return TestClient(app, base_url=LOCAL)


@pytest.fixture
def client():
    with _client() as c:
        yield c


def _auth(token: str) -> dict:
    return {"Authorization": f"Bearer {token}"}


def _open(client, **headers) -> tuple[str, str]:
    r = client.post("/api/session", json=SESSION, headers=headers)
    assert r.status_code == 200, r.text
    return r.json()["session"], r.json()["token"]


def _alive(client, session_id, token) -> dict:
    r = client.get(f"/api/session/{session_id}", headers=_auth(token))
    assert r.status_code == 200, r.text
    return r.json()


def _refused_without_and_with_a_wrong_token(call) -> None:
    """`call(headers)` answers 401 without a token (or with another scheme), 403 with a wrong one."""
    for headers in ({}, {"Authorization": "Bearer "}, {"Authorization": "Basic dXNlcjpwYXNz"}):
        r = call(headers)
        assert r.status_code == 401 and r.headers["www-authenticate"] == "Bearer", (headers, r.status_code)
    r = call(_auth("not-the-token"))
    assert r.status_code == 403 and "not-the-token" not in r.text


def test_opening_a_session_answers_a_fresh_secret(client):
    a, token_a = _open(client)
    b, token_b = _open(client)
    assert len(token_a) >= 43 and token_a != token_b and a != b  # 32 random bytes each
    assert client.app.state.sessions.token(a) == token_a


def test_a_stranger_cannot_close_a_session(client):
    session, token = _open(client)
    _, other = _open(client)  # a token, but another session's
    _refused_without_and_with_a_wrong_token(lambda h: client.delete(f"/api/session/{session}", headers=h))
    assert client.delete(f"/api/session/{session}", headers=_auth(other)).status_code == 403
    assert _alive(client, session, token)["state"] == "new"  # nothing changed
    assert client.delete(f"/api/session/{session}", headers=_auth(token)).status_code == 204
    assert client.get(f"/api/session/{session}", headers=_auth(token)).status_code == 404


def test_a_strangers_junk_answer_does_not_close_the_session(client):
    session, token = _open(client)
    _refused_without_and_with_a_wrong_token(lambda h: client.post(f"/api/session/{session}/answer", json=JUNK, headers=h))
    assert _alive(client, session, token)["state"] == "new"
    assert client.post(f"/api/session/{session}/answer", json=ANSWER, headers=_auth(token)).status_code == 204
    assert client.app.state.sessions.get(session).peer.answers == [ANSWER["sdp"]]


def test_answering_a_pending_session_first_does_not_lock_its_owner_out(client):
    session, token = _open(client)
    _refused_without_and_with_a_wrong_token(lambda h: client.post(f"/api/session/{session}/answer", json=ANSWER, headers=h))
    assert client.app.state.sessions.get(session).peer.answers == []  # the stranger's answer never reached the peer
    assert client.post(f"/api/session/{session}/answer", json=ANSWER, headers=_auth(token)).status_code == 204
    assert _alive(client, session, token)["state"] == "connecting"


def test_the_owners_own_bad_answer_is_still_a_400_that_ends_the_session(client):
    session, token = _open(client)
    r = client.post(f"/api/session/{session}/answer", json=JUNK, headers=_auth(token))
    assert r.status_code == 400 and "unusable answer" in r.json()["detail"]
    assert client.get(f"/api/session/{session}", headers=_auth(token)).status_code == 404


def test_a_sessions_frames_are_its_owners(client):
    session, token = _open(client)
    client.app.state.sessions.get(session).sent_image = lambda seq: np.zeros((4, 4, 3), np.uint8) if seq == 0 else None
    _refused_without_and_with_a_wrong_token(lambda h: client.get(f"/api/session/{session}/frames/0", headers=h))
    r = client.get(f"/api/session/{session}/frames/0", headers=_auth(token))
    assert r.status_code == 200 and r.content[:4] == b"\x89PNG"
    assert client.get(f"/api/session/{session}/frames/1", headers=_auth(token)).status_code == 404


def test_tokens_are_compared_in_constant_time(client, monkeypatch):
    session, token = _open(client)
    calls = []
    real = security.hmac.compare_digest
    monkeypatch.setattr(security.hmac, "compare_digest", lambda a, b: calls.append((a, b)) or real(a, b))
    assert client.delete(f"/api/session/{session}", headers=_auth("x" * len(token))).status_code == 403
    assert calls == [(b"x" * len(token), token.encode())]


def test_the_list_gives_counts_not_ids(client):
    ids = [_open(client) for _ in range(2)]
    listed = client.get("/api/sessions")
    assert listed.json() == {"count": 2, "max": PROTOCOL["limits"]["max_sessions"], "states": {"new": 2}}
    for session, token in ids:
        assert session not in listed.text and token not in listed.text
    # no operator token set: no bearer shows the ids, not even a session's own token
    assert "sessions" not in client.get("/api/sessions", headers=_auth(ids[0][1])).json()


def test_the_operator_token_guards_sessions_and_stills_and_shows_the_ids():
    with _client(operator_token="operator-secret") as client:
        _refused_without_and_with_a_wrong_token(lambda h: client.post("/api/session", json=SESSION, headers=h))
        session, token = _open(client, **_auth("operator-secret"))
        assert client.post("/api/session", json=SESSION, headers=_auth(token)).status_code == 403  # a session's token is not the operator's
        still = {"scene": "nowhere", "camera": CAMERA, "width": 16, "height": 16}
        _refused_without_and_with_a_wrong_token(lambda h: client.post("/api/sample", json=still, headers=h))
        assert client.post("/api/sample", json=still, headers=_auth("operator-secret")).status_code == 404  # past the guard
        assert "sessions" not in client.get("/api/sessions").json()
        listed = client.get("/api/sessions", headers=_auth("operator-secret")).json()
        assert [s["id"] for s in listed["sessions"]] == [session] and listed["count"] == 1
        assert token not in json.dumps(listed)
        # what a page and its session need besides stays open: the page, health, scenes; the owner's calls
        for url in ("/", "/api/health", "/api/scenes", "/scenes/cornell.glb", "/shared/protocol.json"):
            assert client.get(url).status_code == 200, url
        assert client.post(f"/api/session/{session}/answer", json=ANSWER, headers=_auth(token)).status_code == 204


def test_without_an_operator_token_anyone_may_open_and_ask_for_stills(client):
    _open(client)
    still = {"scene": "nowhere", "camera": CAMERA, "width": 16, "height": 16}
    assert client.post("/api/sample", json=still).status_code == 404


def test_loopback_hosts_are_answered_and_others_refused_dns_rebinding(client):
    for host in ("127.0.0.1", "127.0.0.1:8000", "localhost:8000", "LOCALHOST", "[::1]:8000"):
        assert client.get("/api/health", headers={"Host": host}).status_code == 200, host
    for host in ("evil.example", "evil.example:8000", "127.0.0.1.evil.example", "", "[::1"):
        for url in ("/", "/api/health", "/api/sessions"):
            assert client.get(url, headers={"Host": host}).status_code == 400, (url, host)
        assert client.post("/api/session", json=SESSION, headers={"Host": host}).status_code == 400
    assert client.get("/api/sessions").json()["count"] == 0


def test_the_host_list_can_be_given_and_defaults_to_the_bind_address():
    with _client(allowed_hosts=["viewer.example"]) as client:
        assert client.get("/api/health", headers={"Host": "viewer.example"}).status_code == 200
        assert client.get("/api/health", headers={"Host": "127.0.0.1"}).status_code == 400
    assert security.default_hosts("0.0.0.0") == security.default_hosts("::") == ["127.0.0.1", "localhost", "[::1]"]
    assert security.default_hosts("192.168.1.5")[-1] == "192.168.1.5"
    assert security.default_hosts("fe80::1")[-1] == "[fe80::1]"


def test_cors_is_off_by_default_and_on_for_the_given_origins(client):
    preflight = {"Access-Control-Request-Method": "POST", "Access-Control-Request-Headers": "authorization,content-type"}
    r = client.get("/api/health", headers={"Origin": "https://evil.example"})
    assert r.status_code == 200 and "access-control-allow-origin" not in r.headers
    assert "access-control-allow-origin" not in client.options("/api/session", headers={"Origin": "https://evil.example", **preflight}).headers
    with _client(allowed_origins=["https://viewer.example"]) as client:
        pre = client.options("/api/session", headers={"Origin": "https://viewer.example", **preflight})
        assert pre.status_code == 200 and pre.headers["access-control-allow-origin"] == "https://viewer.example"
        assert "authorization" in pre.headers["access-control-allow-headers"].lower()
        r = client.get("/api/health", headers={"Origin": "https://viewer.example"})
        assert r.headers["access-control-allow-origin"] == "https://viewer.example"
        other = client.get("/api/health", headers={"Origin": "https://evil.example"})
        assert "access-control-allow-origin" not in other.headers


def test_a_50_mb_body_is_413_and_its_reply_is_short(client):
    scene = "x" * (50 * 2**20)
    r = client.post("/api/sample", content=json.dumps({"scene": scene, "camera": CAMERA, "width": 16, "height": 16}),
                    headers={"Content-Type": "application/json"})
    assert r.status_code == 413 and len(r.content) < 200 and r.headers["connection"] == "close"
    assert client.post("/api/session", content=b"{" + b" " * (PROTOCOL["limits"]["max_body_bytes"] + 1) + b"}",
                       headers={"Content-Type": "application/json"}).status_code == 413


def _asgi(app, headers: list[tuple[bytes, bytes]], chunks: int, chunk_size: int = 2**20) -> tuple[int, int]:
    """POST /api/sample straight into the ASGI app with a body of `chunks` chunks: the status and
    how many chunks the app read."""
    read, sent = [0], []

    async def receive():
        if read[0] >= chunks:
            return {"type": "http.disconnect"}
        read[0] += 1
        return {"type": "http.request", "body": b"x" * chunk_size, "more_body": read[0] < chunks}

    async def send(message):
        sent.append(message)

    scope = {"type": "http", "asgi": {"version": "3.0"}, "http_version": "1.1", "method": "POST", "scheme": "http",
             "path": "/api/sample", "raw_path": b"/api/sample", "query_string": b"", "root_path": "",
             "headers": [(b"host", b"127.0.0.1"), (b"content-type", b"application/json"), *headers],
             "client": ("127.0.0.1", 5000), "server": ("127.0.0.1", 8000), "state": {}}
    asyncio.run(app(scope, receive, send))
    return next(m["status"] for m in sent if m["type"] == "http.response.start"), read[0]


def test_a_50_mb_body_is_refused_without_being_read_whole():
    app = create_app()
    limit = PROTOCOL["limits"]["max_body_bytes"]
    status, read = _asgi(app, [(b"content-length", str(50 * 2**20).encode())], chunks=50)
    assert (status, read) == (413, 0)  # refused on its declared length: not one byte read
    chunk = 2**16
    status, read = _asgi(app, [(b"transfer-encoding", b"chunked")], chunks=50 * 2**20 // chunk, chunk_size=chunk)
    assert status == 413 and read * chunk <= limit + chunk  # read up to the limit, not on


def test_a_body_within_the_limit_passes_the_limit():
    sdp = "v=0\r\n" + "a=x\r\n" * (PROTOCOL["limits"]["session"]["answer_sdp_max_length"] // 5 - 2)
    with _client() as client:
        session, token = _open(client)
        r = client.post(f"/api/session/{session}/answer", json={"sdp": sdp, "type": "answer"}, headers=_auth(token))
        assert r.status_code == 204, r.text[:200]


def test_error_replies_quote_only_a_short_prefix_of_the_input(client):
    long = "x" * 200_000
    for url, body in [("/api/sample", {"scene": long, "camera": CAMERA, "width": 16, "height": 16}),
                      ("/api/session", {**SESSION, "scene": long}),
                      ("/api/session", {**SESSION, "width": long}),
                      ("/api/session", {**SESSION, long[:1000]: 1})]:
        r = client.post(url, json=body)
        assert r.status_code == 422 and len(r.content) < 2000 and "x" * 200 not in r.text, (url, len(r.content))
    many = client.post("/api/session", json={**SESSION, **{f"extra{i}": i for i in range(5000)}})
    assert many.status_code == 422 and len(many.json()["detail"]) <= security.MAX_ERRORS_LISTED + 1
    assert "4990 more" in many.text
    r = client.get("/api/scenes/" + "y" * 5000)
    assert r.status_code == 404 and len(r.content) < 1000
    r = client.post("/api/session/" + "z" * 5000 + "/answer", json=ANSWER)
    assert r.status_code == 404 and len(r.content) < 1000
    nan = client.post("/api/session", content='{"scene": "cornell", "width": 64, "height": 64, "scale": NaN}',
                      headers={"Content-Type": "application/json"})
    assert nan.status_code == 422 and nan.json()["detail"][0]["input"] == "NaN"


def test_serve_takes_the_token_hosts_and_origins(monkeypatch):
    import uvicorn

    served = {}
    monkeypatch.setattr(uvicorn, "run", lambda app, **kw: served.update(app=app, **kw))
    monkeypatch.setenv("SRSSIS_TOKEN", "from-the-environment")
    assert cli.main(["serve", "--allowed-hosts", "viewer.example", "--allowed-origins", "https://page.example"]) == 0
    with TestClient(served["app"], base_url="http://viewer.example") as client:
        assert client.post("/api/session", json=SESSION).status_code == 401
        assert client.post("/api/session", json={**SESSION, "scene": "nowhere"}, headers=_auth("from-the-environment")).status_code == 404
        assert client.get("/api/health", headers={"Origin": "https://page.example"}).headers["access-control-allow-origin"] == "https://page.example"
        assert client.get("/api/health", headers={"Host": "127.0.0.1"}).status_code == 400
    monkeypatch.delenv("SRSSIS_TOKEN")
    assert cli.main(["serve", "--host", "10.1.2.3", "--token", "on-the-line"]) == 0
    with TestClient(served["app"], base_url="http://10.1.2.3:8000") as client:
        assert client.get("/api/health").status_code == 200 and served["host"] == "10.1.2.3"
        assert client.post("/api/session", json=SESSION, headers=_auth("from-the-environment")).status_code == 403
        assert client.get("/api/health", headers={"Host": "localhost"}).status_code == 200
