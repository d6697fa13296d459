"""The API's documentation and the site icon, both served from here (no CDN: FastAPI's Swagger UI
and ReDoc pages load their scripts from one, and are blank offline). `/docs` lists every route of
the OpenAPI schema with its description and, for a JSON body, its fields, types, ranges and
defaults; `/openapi.json` stays FastAPI's."""

from __future__ import annotations

import html

from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse, Response

router = APIRouter()

# A small icon (the page's grey-blue square with an "S"), as SVG: no binary file to keep.
FAVICON_SVG = ("<svg xmlns='http://www.w3.org/2000/svg' viewBox='0 0 32 32'><rect width='32' height='32' rx='6' fill='#2b4a6b'/>"
               "<text x='16' y='23' font-family='sans-serif' font-size='20' font-weight='bold' fill='#f3c969' "
               "text-anchor='middle'>S</text></svg>")
_RANGE = (("minimum", "≥"), ("exclusiveMinimum", ">"), ("maximum", "≤"), ("exclusiveMaximum", "<"), ("maxLength", "length ≤"))


@router.get("/favicon.ico", include_in_schema=False)
def favicon() -> Response:
    return Response(FAVICON_SVG, media_type="image/svg+xml", headers={"Cache-Control": "max-age=86400"})


@router.get("/docs", response_class=HTMLResponse, include_in_schema=False)
def docs(request: Request) -> str:
    return docs_page(request.app.openapi())


def _type(spec: dict) -> str:
    if "$ref" in spec:
        return spec["$ref"].rsplit("/", 1)[-1]
    if "enum" in spec:
        return " | ".join(repr(v) for v in spec["enum"])
    if "anyOf" in spec:
        return " or ".join(_type(s) for s in spec["anyOf"])
    if spec.get("type") == "array":
        return f"array of {_type(spec.get('items', {}))}"
    return str(spec.get("type", "any"))


def _field(name: str, spec: dict, required: bool) -> str:
    limits = ", ".join(f"{sign} {spec[key]:g}" if isinstance(spec[key], (int, float)) else f"{sign} {spec[key]}"
                       for key, sign in _RANGE if key in spec)
    default = f"default {spec['default']!r}" if "default" in spec else ("required" if required else "optional")
    return (f"<tr><td><code>{html.escape(name)}</code></td><td>{html.escape(_type(spec))}</td>"
            f"<td>{html.escape(limits)}</td><td>{html.escape(default)}</td></tr>")


def _schema_table(schema: dict, schemas: dict) -> str:
    if "$ref" in schema:
        schema = schemas.get(schema["$ref"].rsplit("/", 1)[-1], {})
    props = schema.get("properties", {})
    if not props:
        return ""
    required = set(schema.get("required", []))
    rows = "".join(_field(n, s, n in required) for n, s in props.items())
    return f"<table><tr><th>field</th><th>type</th><th>range</th><th></th></tr>{rows}</table>"


def _operation(path: str, method: str, op: dict, schemas: dict) -> str:
    params = ", ".join(f"<code>{html.escape(p['name'])}</code> ({p.get('in', '')})" for p in op.get("parameters", []))
    body = op.get("requestBody", {}).get("content", {}).get("application/json", {}).get("schema")
    fields = f"<p>JSON body:</p>{_schema_table(body, schemas)}" if body else ""
    codes = ", ".join(sorted(op.get("responses", {})))
    text = html.escape(op.get("description", "")).replace("\n\n", "<br>")
    return (f"<section class='op'><h3><span class='m {method}'>{method.upper()}</span> <code>{html.escape(path)}</code>"
            f" <small>{html.escape(op.get('summary', ''))}</small></h3>"
            f"{f'<p>{text}</p>' if text else ''}{f'<p>Parameters: {params}</p>' if params else ''}{fields}"
            f"<p class='codes'>Answers: {html.escape(codes)}</p></section>")


def docs_page(spec: dict) -> str:
    """The operation list of an OpenAPI document, as one self-contained HTML page."""
    schemas = spec.get("components", {}).get("schemas", {})
    ops = "".join(_operation(path, method, op, schemas) for path, methods in spec.get("paths", {}).items()
                  for method, op in methods.items())
    info = spec.get("info", {})
    return f"""<!doctype html><html lang="en"><head><meta charset="utf-8"><title>{html.escape(info.get('title', 'API'))}: API</title>
<link rel="icon" href="/favicon.ico" type="image/svg+xml">
<style>body{{font:15px system-ui,sans-serif;max-width:62em;margin:2em auto;padding:0 1em}}
.op{{border:1px solid #ccd;border-radius:6px;padding:.2em 1em;margin:.8em 0}} h3{{margin:.5em 0;font-weight:500}}
.m{{display:inline-block;min-width:4.5em;text-align:center;border-radius:4px;color:#fff;font:bold 13px monospace;padding:.2em}}
.get{{background:#2f7bbf}} .post{{background:#3a9a5b}} .delete{{background:#c0392b}} table{{border-collapse:collapse}}
td,th{{padding:.15em .7em;text-align:left;border-bottom:1px solid #eee}} .codes{{color:#666;font-size:13px}}</style></head>
<body><h1>{html.escape(info.get('title', 'API'))} {html.escape(str(info.get('version', '')))}: the JSON API</h1>
<p>Every route of <a href="/openapi.json">/openapi.json</a>, served by this server (works offline). The live session's
data-channel messages are in <a href="/shared/protocol.json">/shared/protocol.json</a>; <a href="/status">/status</a> lists the scenes;
<a href="/">the client</a>. Besides the answers listed, any route may answer 400 (a Host not allowed), 413 (a body over
the limit) and, where a token is needed, 401/403 (README "Security").</p>{ops}</body></html>"""
