"""The HTTP service: status page, scene list and files, shared constants, clear 404s."""

import json

import pytest
from fastapi.testclient import TestClient

from srssis import SrssisError

from srssis import conventions
from srssis.serve import protocol
from srssis.serve.app import create_app
from srssis.scene import registry


@pytest.fixture(scope="module")
def client():
    return TestClient(create_app(), base_url="http://127.0.0.1")


def test_root_serves_the_client(client):
    page = client.get("/")
    assert page.status_code == 200 and "/web/main.js" in page.text  # main.js boots the page (app.js: the view loop)
    assert client.get("/web/main.js").status_code == 200 and client.get("/web/app.js").status_code == 200
    assert client.get("/vendor/three/build/three.module.js").status_code == 200


def test_status_page_lists_the_scenes(client):
    page = client.get("/status")
    assert page.status_code == 200 and "text/html" in page.headers["content-type"]
    for name in registry.BUILTIN:
        assert name in page.text


def test_scene_list_marks_the_default(client):
    scenes = client.get("/api/scenes").json()
    assert [s["name"] for s in scenes][: len(registry.BUILTIN)] == list(registry.BUILTIN)
    assert [s["name"] for s in scenes if s["default"]] == ["cornell"]
    assert "default" in scenes[0]["poses"]


def test_scene_file_is_the_glb_the_server_renders(client):
    r = client.get("/scenes/cornell.glb")
    assert r.status_code == 200 and r.content[:4] == b"glTF"
    assert r.content == registry.builtin_path("cornell").read_bytes()


def test_scene_details_give_poses_as_camera_states(client):
    d = client.get("/api/scenes/cornell").json()
    assert d["triangles"] > 0 and d["emissive_materials"]
    assert set(d["poses"]["default"]) == set(conventions.camera_schema()["required"])
    assert "bench" in d["camera_paths"]


def test_unknown_scene_and_shared_file_are_404(client):
    for url in ("/api/scenes/nowhere", "/scenes/nowhere.glb", "/scenes/..%2Fsecret.glb", "/shared/../pyproject.toml", "/shared/secret.json"):
        r = client.get(url)
        assert r.status_code == 404, url


def test_shared_constants_are_served_verbatim(client):
    r = client.get("/shared/constants.json")
    assert r.json() == json.loads((conventions.SHARED_DIR / "constants.json").read_text())


def test_a_user_glb_can_be_the_default_scene(tmp_path):
    path = tmp_path / "mine.glb"
    path.write_bytes(registry.builtin_path("cornell").read_bytes())
    client = TestClient(create_app(default_scene=str(path)), base_url="http://127.0.0.1")
    assert [s["name"] for s in client.get("/api/scenes").json() if s["default"]] == ["mine"]
    assert client.get("/scenes/mine.glb").content == path.read_bytes()


def test_an_unknown_default_scene_fails_at_start_up():
    with pytest.raises(SrssisError, match="unknown scene"):
        create_app(default_scene="nowhere")


def test_session_requests_are_held_to_the_shared_limits(client):
    limits = protocol.PROTOCOL["limits"]["session"]
    too_wide = {"scene": "cornell", "width": limits["width"]["maximum"] + 1, "height": 64}
    assert client.post("/api/session", json=too_wide).status_code == 422
    nan = '{"scene": "cornell", "width": 64, "height": 64, "scale": NaN}'
    r = client.post("/api/session", content=nan, headers={"Content-Type": "application/json"})
    assert r.status_code == 422 and r.json()["detail"]
    r = client.post("/api/session", json={"scene": "nowhere", "width": 64, "height": 64})
    assert r.status_code == 404 and "unknown scene 'nowhere'" in r.json()["detail"]


def test_unknown_sessions_are_404_and_the_list_starts_empty(client):
    assert client.get("/api/sessions").json() == {"count": 0, "max": protocol.PROTOCOL["limits"]["max_sessions"], "states": {}}
    assert client.post("/api/session/nope/answer", json={"sdp": "x", "type": "answer"}).status_code == 404
    assert client.delete("/api/session/nope").status_code == 404
    assert client.get("/api/session/nope/frames/0").status_code == 404
