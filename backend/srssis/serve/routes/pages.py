"""The page itself, a status page, health, and the shared conventions files."""

from __future__ import annotations

import html

from fastapi import APIRouter, HTTPException
from fastapi.responses import FileResponse, HTMLResponse

from srssis import __version__, conventions, paths
from srssis.serve.catalog import SceneCatalog
from srssis.serve.routes import Catalog, Service
from srssis.serve.routes.workers import summary

SHARED_FILES = ("constants.json", "camera.schema.json", "protocol.json")

router = APIRouter()


@router.get("/")
def client() -> FileResponse:
    return FileResponse(paths.WEB_DIR / "index.html", media_type="text/html")


@router.get("/status", response_class=HTMLResponse)
def status(catalog: Catalog, service: Service) -> str:
    return status_page(catalog, summary(service.status()))


@router.get("/api/health")
def health(catalog: Catalog) -> dict:
    return {"status": "ok", "version": __version__, "default_scene": catalog.default}


@router.get("/shared/{filename}")
def shared_file(filename: str) -> FileResponse:
    if filename not in SHARED_FILES:
        raise HTTPException(status_code=404, detail=f"no shared file {filename!r}")
    return FileResponse(conventions.SHARED_DIR / filename, media_type="application/json")


def workers_section(workers: dict | None) -> str:
    """The render workers, as counts (GET /api/workers, the operator's, names hosts and processes)."""
    if workers is None:
        return ""
    w = {k: html.escape(", ".join(v) if isinstance(v, list) else str(v)) for k, v in workers.items()}
    return (f"<h2>Render workers</h2><p>{w['renderer']}: {w['up']} of {w['workers']} up ({w['devices'] or 'no device yet'}); "
            f"scenes loaded: {w['scenes'] or 'none'}; jobs done: {w['jobs']}; live jobs waiting: {w['live']}, stills in hand: "
            f"{w['stills']}, rendering now: {w['running']}. <code>GET /api/workers</code>: each worker.</p>")


def status_page(catalog: SceneCatalog, workers: dict | None = None) -> str:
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
<h2>Scenes</h2><table><tr><th>name</th><th>description</th><th>file</th></tr>{rows}</table>{workers_section(workers)}
<h2>JSON API</h2><ul>
<li><a href="/api/health">/api/health</a></li>
<li><a href="/api/scenes">/api/scenes</a>: the scenes and their poses; <code>/api/scenes/NAME</code>: details, poses as camera states</li>
<li><code>/scenes/NAME.glb</code>: the scene file both halves render</li>
<li><code>POST /api/sample</code> <code>{{"scene", "camera", "width", "height", "spp", "seed", "max_depth"}}</code>: one sample
frame rendered now, as <code>{{"meta", "encoded" (PNG data URL), "mean_irradiance"}}</code></li>
<li><code>POST /api/session</code>: a live session, as <code>{{"session", "token", "sdp", "type": "offer"}}</code>; its answer
(<code>POST /api/session/ID/answer</code>), <code>DELETE</code>, state and frames need <code>Authorization: Bearer &lt;token&gt;</code>;
<a href="/api/sessions">/api/sessions</a>: how many there are. With an operator token set, opening a session and a still need it too.</li>
<li><a href="/api/workers">/api/workers</a>: the render workers (device, scenes loaded, jobs done) and the render queue; with an operator token set, it needs it</li>
<li><a href="/shared/constants.json">/shared/constants.json</a>, <a href="/shared/camera.schema.json">/shared/camera.schema.json</a>: the shared conventions</li>
<li><a href="/docs">/docs</a>: OpenAPI</li>
<li><a href="/web/inspect.html?scene={html.escape(catalog.default)}">/web/inspect.html?scene=NAME</a>: the scene as three.js loads it</li></ul></body></html>"""
