"""`srssis serve --workers 1` as an operator runs it: a local Ray instance and one render worker,
a still (POST /api/sample) rendered there, byte for byte what the in-process renderer gives,
GET /api/workers behind the operator token, and nothing of Ray left once the server stops."""

import base64
import json
import os
import signal
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

pytest.importorskip("ray")

from srssis.bench.harness import free_port_ray_leaves_alone  # noqa: E402
from srssis.camera import Camera  # noqa: E402
from srssis.render.service import LocalRenderer, RenderService, StillRequest  # noqa: E402
from srssis.scene import registry  # noqa: E402

pytestmark = pytest.mark.slow  # a server process, a Ray instance and a worker process

SRSSIS = str(Path(sys.executable).with_name("srssis"))
TOKEN = "operator-secret-for-the-test"
CAMERA = Camera.look_at((0.0, 1.0, 3.4), (0.0, 1.0, 0.0), fov=45.0)


def call(url: str, body: dict | None = None, token: str | None = TOKEN):
    headers = {"Content-Type": "application/json", **({"Authorization": f"Bearer {token}"} if token else {})}
    data = json.dumps(body).encode() if body is not None else None
    try:
        with urllib.request.urlopen(urllib.request.Request(url, data=data, headers=headers), timeout=120) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as exc:
        return exc.code, json.loads(exc.read() or b"{}")


def gone(pid: int, within_s: float) -> bool:
    deadline = time.monotonic() + within_s
    while time.monotonic() < deadline:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.2)
    return False


def test_serve_with_one_ray_worker_renders_a_still(tmp_path):
    port = free_port_ray_leaves_alone()  # Ray starts, and takes its ports, before the server binds this one
    url = f"http://127.0.0.1:{port}"
    log = tmp_path / "serve.log"
    env = {**os.environ, "SRSSIS_TOKEN": TOKEN}
    with open(log, "wb") as out:
        proc = subprocess.Popen([SRSSIS, "serve", "--port", str(port), "--workers", "1"], stdout=out,
                                stderr=subprocess.STDOUT, env=env, start_new_session=True)
    try:
        deadline = time.monotonic() + 90
        while True:
            try:
                urllib.request.urlopen(url + "/api/health", timeout=2)
                break
            except OSError:
                assert proc.poll() is None and time.monotonic() < deadline, log.read_text()
                time.sleep(0.3)
        assert "1 render workers on a local Ray instance" in log.read_text()
        body = {"scene": "cornell", "camera": CAMERA.model_dump(), "width": 24, "height": 16, "spp": 8, "seed": 4}
        status, answer = call(url + "/api/sample", body)
        assert status == 200, answer
        path = str(registry.resolve("cornell"))
        service = RenderService(LocalRenderer())
        try:
            expected = service.submit(StillRequest(scene="cornell", scene_path=path, camera=CAMERA, width=24, height=16,
                                                   spp=8, seed=4)).result(timeout=120)
        finally:
            service.close()
        assert base64.b64decode(answer["encoded"].split(",", 1)[1]) == expected.png
        assert call(url + "/api/workers", token=None)[0] == 401  # the operator's
        status, listed = call(url + "/api/workers")
        assert status == 200 and listed["renderer"] == "RayRenderer" and listed["dashboard"] is None
        (worker,) = listed["workers"]
        assert worker["state"] == "up" and worker["jobs"] >= 1 and worker["scenes"] and worker["device"] == expected.meta["variant"]
        with urllib.request.urlopen(url + "/status", timeout=10) as r:
            assert "Render workers" in r.read().decode()
        worker_pid = worker["pid"]
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=60)
    assert gone(worker_pid, 20), "the Ray worker outlived the server"
