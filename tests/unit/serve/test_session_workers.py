"""A live session while no render worker is up (srssis.render.ray_workers' NoWorkers): the client
gets a clear `error` message, the session stays open, and it renders again once a worker is back.
GET /api/workers and /status with the in-process renderer."""

import asyncio

from fastapi.testclient import TestClient
from test_session import POSE, FakeService, _open, _until

from srssis.render.service import NoWorkers
from srssis.serve.app import create_app
from srssis.serve.session import live


class FlakyService(FakeService):
    """No worker for the first `gone` jobs, then samples as usual."""

    def __init__(self, make_sample, gone: int):
        super().__init__(make_sample)
        self.gone = gone

    async def sample(self, job, previous=None, owner=None, history=None):
        if self.gone > 0:
            self.gone -= 1
            raise NoWorkers("no render worker is available (worker 0: down); rendering resumes when one returns")
        return await super().sample(job, previous, owner, history)


def test_with_no_worker_a_session_says_so_and_resumes_when_one_returns(make_sample, monkeypatch):
    monkeypatch.setattr(live, "NO_WORKERS_RETRY_S", 0.05)

    async def scenario():
        _, session, peer = await _open(FlakyService(make_sample, gone=2), max_spp=4, jitter=False)  # one grid: one frame, then quiet
        peer.on_message(POSE)
        await _until(lambda: len(peer.messages("frame")) == 1)
        errors = [m["message"] for m in peer.messages("error")]
        assert len(errors) == 2 and all("no render worker is available" in e and "resumes" in e for e in errors)
        assert {m.get("code") for m in peer.messages("error")} == {"no_workers"}  # the page acts on it
        assert not session.closed and peer.messages("frame")[0]["meta"]["spp"] == 4
        await session.close()

    asyncio.run(scenario())


def test_the_workers_route_is_the_operators_and_status_sums_it_up():
    with TestClient(create_app(operator_token="secret"), base_url="http://127.0.0.1") as client:
        assert client.get("/api/workers").status_code == 401
        answer = client.get("/api/workers", headers={"Authorization": "Bearer secret"}).json()
        assert answer["renderer"] == "LocalRenderer" and answer["threads"] == 1 and answer["dashboard"] is None
        assert answer["queue"] == {"live": 0, "stills": 0, "running": 0}
        (worker,) = answer["workers"]
        assert worker["name"] == "in-process" and worker["state"] == "up" and worker["jobs"] == 0
        page = client.get("/status").text
        assert "Render workers" in page and "LocalRenderer: 1 of 1 up" in page and "/api/workers" in page
