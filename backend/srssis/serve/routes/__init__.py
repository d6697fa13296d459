"""The HTTP routes, one APIRouter per concern; each reaches the server's parts (set on
`app.state` by `create_app`) through the dependencies below. `OPERATOR` (the operator token,
when one is set: srssis.serve.security) guards the routes that cost the server work; `create_app`
puts it on the stills' router, routes/session.py on opening a session."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from srssis.render.service import RenderService
from srssis.serve.catalog import SceneCatalog
from srssis.serve.security import require_operator
from srssis.serve.session import SessionManager


def _catalog(request: Request) -> SceneCatalog:
    return request.app.state.catalog


def _service(request: Request) -> RenderService:
    return request.app.state.render_service


def _sessions(request: Request) -> SessionManager:
    return request.app.state.sessions


Catalog = Annotated[SceneCatalog, Depends(_catalog)]
Service = Annotated[RenderService, Depends(_service)]
Sessions = Annotated[SessionManager, Depends(_sessions)]
OPERATOR = Depends(require_operator)


def client_address(request: Request) -> str:
    """Whose quota (live sessions, stills in flight) a request counts against: the peer's address
    (no proxy header is trusted: behind a reverse proxy every client is the proxy)."""
    return request.client.host if request.client is not None else "unknown"
