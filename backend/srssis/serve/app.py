"""The FastAPI app: the scenes (GLB bytes and their poses), the shared constants, still sample
frames rendered on request, and a status page."""

from __future__ import annotations

import html
import math
import os
from contextlib import asynccontextmanager
from functools import lru_cache
from pathlib import Path

from typing import Literal

from fastapi import FastAPI, HTTPException, Request
from pydantic import BaseModel, ConfigDict, Field
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse, Response
from fastapi.staticfiles import StaticFiles
from starlette.concurrency import run_in_threadpool

from srssis import SrssisError, __version__

from srssis import conventions
from srssis.stream.sample_io import png_bytes
from srssis.scene import registry
from srssis.serve.session import SessionManager, SessionOptions, use_ice_hosts
from srssis.render.service import RenderService, SampleRequest, ServiceBusy, StillRequest, sample_response
from srssis import paths


class SessionRequest(BaseModel):
    """POST /api/session: what a live session should stream."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    scene: str = Field(max_length=200)
    mode: Literal["srssis", "pixel"] = "srssis"
    codec: Literal["h264", "vp8"] = "h264"
    width: int = Field(ge=16, le=4096)
    height: int = Field(ge=16, le=4096)
    scale: float = Field(4.0, ge=1, le=16)
    target_rate: float = Field(4.0, gt=0, le=60)
    max_spp: int = Field(256, ge=1, le=65536)
    bitrate: int = Field(1_500_000, ge=100_000, le=20_000_000)


class AnswerRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")
    sdp: str = Field(max_length=100_000)
    type: Literal["answer"]

SHARED_FILES = ("constants.json", "camera.schema.json", "protocol.json")
# The client's own modules and the npm packages it imports: served locally, never from a CDN.
STATIC_MOUNTS = {"/web": paths.WEB_DIR, "/vendor/three": paths.NODE_MODULES / "three", "/vendor/lil-gui": paths.NODE_MODULES / "lil-gui" / "dist"}


class SceneCatalog:
    """The scenes this server offers: the built-ins plus, optionally, one user file (by its stem)."""

    def __init__(self, default_scene: str):
        self.extra: dict[str, Path] = {}
        if default_scene in registry.BUILTIN:
            self.default = default_scene
        else:
            path = registry.resolve(default_scene)
            self.default = path.stem
            self.extra[path.stem] = path
        self.path(self.default)  # fail at start-up, not on the first request, if it cannot load

    def names(self) -> list[str]:
        return [*registry.BUILTIN, *self.extra]

    def path(self, name: str) -> Path:
        if name in self.extra:
            return self.extra[name]
        if name not in registry.BUILTIN:
            raise HTTPException(status_code=404, detail=f"unknown scene {name!r}; known: {', '.join(self.names())}")
        return registry.builtin_path(name)

    def summary(self, name: str) -> dict:
        return {"name": name, "default": name == self.default, "url": f"/scenes/{name}.glb",
                "description": registry.describe(name) if name in registry.BUILTIN else str(self.extra[name].name),
                "poses": list(registry.builtin_poses(name)) if name in registry.BUILTIN else None}

    def details(self, name: str) -> dict:
        path = self.path(name)
        return {**self.summary(name), **_scene_facts(path)}


@lru_cache(maxsize=16)
def _scene_facts(path: Path) -> dict:
    from srssis.scene.gltf import load_gltf

    scene = load_gltf(path)
    return {
        "triangles": scene.triangle_count,
        "meshes": len(scene.meshes),
        "lights": [{"name": l.name, "type": l.kind} for l in scene.lights],
        "emissive_materials": [m.name for m in scene.materials if m.is_emissive],
        "environment": scene.environment["type"] if scene.environment else None,
        "poses": {name: cam.model_dump() for name, cam in scene.poses.items()},
        "camera_paths": list(scene.camera_paths),
        "warnings": scene.warnings,
    }


def _status_page(catalog: SceneCatalog) -> str:
    rows = "".join(
        f"<tr><td><a href='/api/scenes/{html.escape(n)}'>{html.escape(n)}</a>{' (default)' if n == catalog.default else ''}</td>"
        f"<td>{html.escape(catalog.summary(n)['description'])}</td><td><a href='/scenes/{html.escape(n)}.glb'>GLB</a></td></tr>"
        for n in catalog.names()
    )
    return f"""<!doctype html><html lang="en"><head><meta charset="utf-8"><title>SRSSIS-web</title>
<style>body{{font:15px system-ui,sans-serif;max-width:60em;margin:2em auto}}td,th{{padding:.2em .8em;text-align:left}}</style></head>
<body><h1>SRSSIS-web {__version__}</h1>
<p>Server for super-resolution screen-space irradiance sampling. <a href="/">The client</a> (<code>/?scene=NAME&amp;scale=2</code>);
this page lists what the server has.</p>
<h2>Scenes</h2><table><tr><th>name</th><th>description</th><th>file</th></tr>{rows}</table>
<h2>JSON API</h2><ul>
<li><a href="/api/health">/api/health</a></li>
<li><a href="/api/scenes">/api/scenes</a>: the scenes and their poses; <code>/api/scenes/NAME</code>: details, poses as camera states</li>
<li><code>/scenes/NAME.glb</code>: the scene file both halves render</li>
<li><code>POST /api/sample</code> <code>{{"scene", "camera", "width", "height", "spp", "seed", "max_depth"}}</code>: one sample
frame rendered now, as <code>{{"meta", "encoded" (PNG data URL), "mean_irradiance"}}</code></li>
<li><a href="/shared/constants.json">/shared/constants.json</a>, <a href="/shared/camera.schema.json">/shared/camera.schema.json</a>: the shared conventions</li>
<li><a href="/docs">/docs</a>: OpenAPI</li>
<li><a href="/web/inspect.html?scene={html.escape(catalog.default)}">/web/inspect.html?scene=NAME</a>: the scene as three.js loads it</li></ul></body></html>"""


def _json_safe(value):
    """NaN and infinities (which a request may carry: Python's JSON parser accepts them) as strings."""
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    return value


async def _validation_error(_request: Request, exc: RequestValidationError) -> JSONResponse:
    # FastAPI's own handler echoes the invalid input, and fails on a NaN in it (500 instead of 422)
    return JSONResponse(status_code=422, content={"detail": _json_safe(jsonable_encoder(exc.errors()))})


def create_app(default_scene: str = registry.DEFAULT_SCENE, render_service: RenderService | None = None,
               ice_hosts: list[str] | None = None, max_sessions: int | None = None) -> FastAPI:
    catalog = SceneCatalog(default_scene)
    service = render_service if render_service is not None else RenderService()
    sessions = SessionManager(service, max_sessions)
    hosts = ice_hosts if ice_hosts is not None else [h for h in os.environ.get("SRSSIS_ICE_HOSTS", "").split(",") if h.strip()]
    use_ice_hosts([h.strip() for h in hosts])

    @asynccontextmanager
    async def lifespan(_app: FastAPI):
        yield
        await sessions.close_all()
        service.close()

    app = FastAPI(title="SRSSIS-web", version=__version__, lifespan=lifespan)
    app.state.catalog, app.state.render_service, app.state.sessions = catalog, service, sessions
    app.add_exception_handler(RequestValidationError, _validation_error)

    @app.get("/")
    def client() -> FileResponse:
        return FileResponse(paths.WEB_DIR / "index.html", media_type="text/html")

    @app.get("/status", response_class=HTMLResponse)
    def status() -> str:
        return _status_page(catalog)

    @app.get("/api/health")
    def health() -> dict:
        return {"status": "ok", "version": __version__, "default_scene": catalog.default}

    @app.get("/api/scenes")
    def list_scenes() -> list[dict]:
        return [catalog.summary(n) for n in catalog.names()]

    @app.get("/api/scenes/{name}")
    def scene_details(name: str) -> dict:
        return catalog.details(name)

    @app.get("/scenes/{name}.glb")
    def scene_file(name: str) -> FileResponse:
        return FileResponse(catalog.path(name), media_type="model/gltf-binary")

    @app.post("/api/sample")
    async def sample(body: SampleRequest) -> dict:
        """One sample frame of a catalog scene: meta.json, encoded.png (as a data URL) and the mean
        irradiance, exactly as `srssis render` writes them for the same inputs."""
        path = await run_in_threadpool(catalog.path, body.scene)  # 404; a built-in may be generated first
        request = StillRequest.from_body(body, path)
        try:
            request.check()
            frame = await service.render(request)
        except ServiceBusy as exc:
            raise HTTPException(status_code=503, detail=str(exc), headers={"Retry-After": "1"}) from None
        except SrssisError as exc:
            raise HTTPException(status_code=400, detail=str(exc)) from None
        return sample_response(frame)

    @app.post("/api/session")
    async def open_session(body: SessionRequest) -> dict:
        """Signalling, step 1: a session and the server's SDP offer (video track + data channel)."""
        path = await run_in_threadpool(catalog.path, body.scene)
        if sessions.full():
            raise HTTPException(status_code=503, detail=f"too many live sessions ({sessions.max_sessions}); try again later")
        options = SessionOptions(scene=body.scene, scene_path=str(path), **body.model_dump(exclude={"scene"}))
        session, sdp = await sessions.open(options)
        return {"session": session.id, "sdp": sdp, "type": "offer"}

    @app.post("/api/session/{session_id}/answer", status_code=204)
    async def answer_session(session_id: str, body: AnswerRequest) -> None:
        """Signalling, step 2: the browser's answer; the session then lives on the peer connection."""
        session = sessions.sessions.get(session_id)
        if session is None:
            raise HTTPException(status_code=404, detail=f"no session {session_id!r}")
        try:
            await session.accept(body.sdp)
        except Exception as exc:  # aiortc raises ValueError and others on SDP it cannot use
            await session.close()
            raise HTTPException(status_code=400, detail=f"unusable answer: {type(exc).__name__}: {exc}"[:300]) from None

    @app.delete("/api/session/{session_id}", status_code=204)
    async def close_session(session_id: str) -> None:
        session = sessions.sessions.get(session_id)
        if session is None:
            raise HTTPException(status_code=404, detail=f"no session {session_id!r}")
        await session.close()

    @app.get("/api/session/{session_id}/frames/{seq}")
    def sent_frame(session_id: str, seq: int) -> Response:
        """One of a session's last frames exactly as it went into the video encoder (PNG): what the
        client's decoded frame must equal."""
        session = sessions.sessions.get(session_id)
        image = session.sent_images.get(seq) if session is not None else None
        if image is None:
            raise HTTPException(status_code=404, detail=f"no frame {seq} of session {session_id!r} kept")
        return Response(png_bytes(image), media_type="image/png")

    @app.get("/api/sessions")
    def list_sessions() -> list[dict]:
        return [{"id": s.id, "scene": s.options.scene, "mode": s.options.mode, "frames": s.frames_sent,
                 "state": s.pc.connectionState} for s in sessions.sessions.values()]

    @app.get("/shared/{filename}")
    def shared_file(filename: str) -> FileResponse:
        if filename not in SHARED_FILES:
            raise HTTPException(status_code=404, detail=f"no shared file {filename!r}")
        return FileResponse(conventions.SHARED_DIR / filename, media_type="application/json")

    for url, folder in STATIC_MOUNTS.items():
        if folder.is_dir():
            app.mount(url, StaticFiles(directory=folder), name=url.strip("/"))
    return app
