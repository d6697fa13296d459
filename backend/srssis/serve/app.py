"""The FastAPI app: the parts of one server (scene catalog, render service, live sessions) on
`app.state`, the routes (srssis.serve.routes: pages, scenes, still samples, live sessions), the
error handlers and the client's static files."""

from __future__ import annotations

import math
import os
from contextlib import asynccontextmanager

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from fastapi.staticfiles import StaticFiles

from srssis import __version__, paths
from srssis.render.service import RenderService
from srssis.scene import registry
from srssis.serve.catalog import SceneCatalog, UnknownScene
from srssis.serve.routes import pages, sample, scenes, session
from srssis.serve.rtc_compat import use_ice_hosts
from srssis.serve.session import SessionManager

# The client's own modules and the npm packages it imports: served locally, never from a CDN.
STATIC_MOUNTS = {"/web": paths.WEB_DIR, "/vendor/three": paths.NODE_MODULES / "three", "/vendor/lil-gui": paths.NODE_MODULES / "lil-gui" / "dist"}


def json_safe(value):
    """NaN and infinities (which a request may carry: Python's JSON parser accepts them) as strings."""
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


async def _validation_error(_request: Request, exc: RequestValidationError) -> JSONResponse:
    # FastAPI's own handler echoes the invalid input, and fails on a NaN in it (500 instead of 422)
    return JSONResponse(status_code=422, content={"detail": json_safe(jsonable_encoder(exc.errors()))})


async def _unknown_scene(_request: Request, exc: UnknownScene) -> JSONResponse:
    return JSONResponse(status_code=404, content={"detail": str(exc)})


def create_app(default_scene: str = registry.DEFAULT_SCENE, render_service: RenderService | None = None,
               ice_hosts: list[str] | None = None, max_sessions: int | None = None) -> FastAPI:
    catalog = SceneCatalog(default_scene)
    service = render_service if render_service is not None else RenderService()
    sessions = SessionManager(service, max_sessions)
    hosts = ice_hosts if ice_hosts is not None else os.environ.get("SRSSIS_ICE_HOSTS", "").split(",")
    use_ice_hosts([h.strip() for h in hosts if h.strip()])

    @asynccontextmanager
    async def lifespan(_app: FastAPI):
        yield
        await sessions.close_all()
        service.close()

    app = FastAPI(title="SRSSIS-web", version=__version__, lifespan=lifespan)
    app.state.catalog, app.state.render_service, app.state.sessions = catalog, service, sessions
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(UnknownScene, _unknown_scene)
    for module in (pages, scenes, sample, session):
        app.include_router(module.router)
    for url, folder in STATIC_MOUNTS.items():
        if folder.is_dir():
            app.mount(url, StaticFiles(directory=folder), name=url.strip("/"))
    return app
