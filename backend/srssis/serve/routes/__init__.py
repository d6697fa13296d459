"""The HTTP routes, one APIRouter per concern; each reaches the server's parts (set on
`app.state` by `create_app`) through the dependencies below."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from srssis.render.service import RenderService
from srssis.serve.catalog import SceneCatalog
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
