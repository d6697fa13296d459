"""The FastAPI app: the parts of one server (scene catalog, render service, live sessions) on
`app.state`, the routes (srssis.serve.routes: pages, scenes, still samples, live sessions), the
access model around them (srssis.serve.security: operator token, Host allowlist, CORS, body
limit), the error handlers and the client's static files."""

from __future__ import annotations

import asyncio
import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from contextlib import asynccontextmanager

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from fastapi.staticfiles import StaticFiles

from srssis import __version__, paths
from srssis.render.service import RenderService
from srssis.scene import registry
from srssis.serve.catalog import SceneCatalog, UnknownScene
from srssis.serve.routes import docs, pages, sample, scenes, session, workers
from srssis.serve.routes import OPERATOR
from srssis.serve.rtc_compat import use_ice_hosts
from srssis.serve.security import clip, default_hosts, install, validation_errors
from srssis.serve.session import SessionManager

# The client's own modules and the npm packages it imports: served locally, never from a CDN.
STATIC_MOUNTS = {"/web": paths.WEB_DIR, "/vendor/three": paths.NODE_MODULES / "three", "/vendor/lil-gui": paths.NODE_MODULES / "lil-gui" / "dist"}
# The event loop's default executor (aiortc's and aioice's address lookups): a fixed size rather
# than asyncio's min(32, cores + 4), so that the threads a server keeps after load (a pool never
# shrinks) are bounded by constants on any machine (e2e/test_soak.py).
IO_THREADS = 4


async def _validation_error(_request: Request, exc: RequestValidationError) -> JSONResponse:
    # FastAPI's own handler echoes the whole invalid input, and fails on a NaN in it (500, not 422)
    return JSONResponse(status_code=422, content={"detail": validation_errors(exc.errors())})


async def _unknown_scene(_request: Request, exc: UnknownScene) -> JSONResponse:
    return JSONResponse(status_code=404, content={"detail": clip(str(exc), 300)})


def create_app(default_scene: str = registry.DEFAULT_SCENE, render_service: RenderService | None = None,
               ice_hosts: list[str] | None = None, max_sessions: int | None = None, operator_token: str | None = None,
               allowed_hosts: Sequence[str] | None = None, allowed_origins: Sequence[str] = (),
               max_sessions_per_client: int | None = None, max_stills_per_client: int | None = None) -> FastAPI:
    """The server. `operator_token`: what opening a session or rendering a still needs (none:
    anyone who can reach the server may); `allowed_hosts`: the Host names it answers (default:
    the loopback names, srssis.serve.security.default_hosts); `allowed_origins`: other origins
    whose pages may call the API (CORS; none by default). `max_sessions_per_client`,
    `max_stills_per_client`: what one client address may hold at once (live sessions; stills
    rendering or waiting)."""
    catalog = SceneCatalog(default_scene)
    quota = {"max_stills_per_client": max_stills_per_client} if max_stills_per_client else {}
    service = render_service if render_service is not None else RenderService(**quota)
    sessions = SessionManager(service, max_sessions, max_per_client=max_sessions_per_client)
    hosts = ice_hosts if ice_hosts is not None else os.environ.get("SRSSIS_ICE_HOSTS", "").split(",")
    use_ice_hosts([h.strip() for h in hosts if h.strip()])

    @asynccontextmanager
    async def lifespan(_app: FastAPI):
        asyncio.get_running_loop().set_default_executor(ThreadPoolExecutor(IO_THREADS, thread_name_prefix="srssis-io"))
        yield
        await sessions.close_all()
        service.close()

    # docs_url, redoc_url: FastAPI's pages load their scripts from a CDN (blank offline); /docs is routes/docs.py's
    app = FastAPI(title="SRSSIS-web", version=__version__, lifespan=lifespan, docs_url=None, redoc_url=None)
    app.state.catalog, app.state.render_service, app.state.sessions = catalog, service, sessions
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(UnknownScene, _unknown_scene)
    install(app, operator_token, default_hosts() if allowed_hosts is None else allowed_hosts, allowed_origins)
    for module in (pages, scenes, session, docs):
        app.include_router(module.router)
    app.include_router(sample.router, dependencies=[OPERATOR])  # a still costs render time: the operator's
    app.include_router(workers.router, dependencies=[OPERATOR])  # it names hosts and processes: the operator's
    for url, folder in STATIC_MOUNTS.items():
        if folder.is_dir():
            app.mount(url, StaticFiles(directory=folder), name=url.strip("/"))
    return app
