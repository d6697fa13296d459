"""What a newcomer's browser asks for besides the client (issue 15): API docs that work offline
(no CDN), a site icon, a full server's 503 with the Retry-After the page honours, and the modes
the page offers (shared/constants.json) being the server's."""

import re
from functools import partial

from fastapi.testclient import TestClient

from srssis import conventions
from srssis.serve.app import create_app
from srssis.serve.protocol import PROTOCOL
from srssis.serve.session import LiveSession
from srssis.serve.session.framing import FRAMERS


class _Peer:
    def __init__(self, *args, **kwargs):
        self.connection_state, self.channel_state = "new", "none"

    async def offer(self) -> str:
        return "v=0 fake offer"

    def transport_count(self):
        return None

    def send(self, text) -> None:
        pass

    async def close(self) -> None:
        self.connection_state = "closed"


def _client(**kw) -> TestClient:
    app = create_app(**kw)
    app.state.sessions.session_factory = partial(LiveSession, peer_factory=_Peer)
    return TestClient(app, base_url="http://127.0.0.1")


def test_docs_list_every_route_without_a_cdn():
    with _client() as client:
        page = client.get("/docs")
        assert page.status_code == 200 and "text/html" in page.headers["content-type"]
        assert not re.search(r"""(src|href)=["']?https?://""", page.text), "the docs page loads nothing from elsewhere"
        for path in client.get("/openapi.json").json()["paths"]:
            assert f"<code>{path}</code>" in page.text, path
        assert "target_rate" in page.text and "≤ 16" in page.text  # a body's fields and ranges (SessionRequest.scale)
        assert client.get("/redoc").status_code == 404  # FastAPI's ReDoc page would load a CDN script


def test_the_site_icon_is_served():
    with _client() as client:
        icon = client.get("/favicon.ico")
        assert icon.status_code == 200 and icon.headers["content-type"].startswith("image/svg+xml") and "<svg" in icon.text


def test_a_full_server_says_when_to_try_again():
    with _client(max_sessions=1) as client:
        body = {"scene": "cornell", "width": 64, "height": 64}
        assert client.post("/api/session", json=body).status_code == 200
        refused = client.post("/api/session", json=body)
        assert refused.status_code == 503 and "too many live sessions" in refused.json()["detail"]
        assert refused.headers["retry-after"] == str(PROTOCOL["limits"]["session"]["retry_after_s"])


def test_the_pages_modes_are_the_servers():
    assert conventions.constants()["stream"]["modes"] == list(FRAMERS)
