"""The scenes: the list with their poses, one scene's details, and the GLB both halves render."""

from __future__ import annotations

from fastapi import APIRouter
from fastapi.responses import FileResponse

from srssis.serve.routes import Catalog

router = APIRouter()


@router.get("/api/scenes")
def list_scenes(catalog: Catalog) -> list[dict]:
    return [catalog.summary(n) for n in catalog.names()]


@router.get("/api/scenes/{name}")
def scene_details(name: str, catalog: Catalog) -> dict:
    return catalog.details(name)


@router.get("/scenes/{name}.glb")
def scene_file(name: str, catalog: Catalog) -> FileResponse:
    return FileResponse(catalog.path(name), media_type="model/gltf-binary")
