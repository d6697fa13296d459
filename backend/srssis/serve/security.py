"""Who may do what (README "Security"): the secrets, the Host allowlist, CORS, the body limit and
error replies that never echo more than a short prefix of their input.

- A live session belongs to whoever opened it: `POST /api/session` answers with its secret token
  (`new_token`), and answer, DELETE, the session's state and its frames need `Authorization:
  Bearer <token>` (`check_bearer`: 401 without one, 403 for a wrong one, compared in constant time).
- An optional operator token (`srssis serve --token`, `SRSSIS_TOKEN`) guards what costs the server
  work, opening a session and rendering a still, and shows the session ids in `GET /api/sessions`.
- `TrustedHostMiddleware` refuses a Host that is not on the list (400: DNS rebinding); CORS is off
  unless origins are given; `BodyLimit` refuses a body over the limit (413) without reading it.
"""

from __future__ import annotations

import hmac
import json
import secrets
from collections.abc import Sequence

from fastapi import FastAPI, HTTPException, Request
from starlette.middleware.cors import CORSMiddleware
from starlette.middleware.trustedhost import TrustedHostMiddleware
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from srssis.serve.protocol import PROTOCOL

LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "[::1]")
ANY_ADDRESS = ("0.0.0.0", "::", "")
MAX_BODY_BYTES = PROTOCOL["limits"]["max_body_bytes"]
ECHO_MAX_CHARS = 80  # of any input an error reply quotes
MAX_ERRORS_LISTED = 10  # a 422 names the first few problems of a body, and how many more there are
TOKEN_BYTES = 32


def new_token() -> str:
    """A secret: 32 random bytes, URL-safe base64 (43 characters)."""
    return secrets.token_urlsafe(TOKEN_BYTES)


def same_secret(given: str, expected: str) -> bool:
    """Constant-time equality (hmac.compare_digest), so timing tells nothing of the secret."""
    return hmac.compare_digest(given.encode("utf-8", "surrogateescape"), expected.encode("utf-8", "surrogateescape"))


def bearer(request: Request) -> str | None:
    """The token of an `Authorization: Bearer <token>` header, else None."""
    scheme, _, token = request.headers.get("authorization", "").partition(" ")
    if scheme.lower() != "bearer" or not token.strip():
        return None
    return token.strip()


def check_bearer(request: Request, expected: str, what: str) -> None:
    """401 without a bearer token, 403 with one that is not `expected`."""
    given = bearer(request)
    if given is None:
        raise HTTPException(status_code=401, detail=f"{what} needs its token (Authorization: Bearer <token>)",
                            headers={"WWW-Authenticate": "Bearer"})
    if not same_secret(given, expected):
        raise HTTPException(status_code=403, detail=f"wrong token for {what}")


def operator_token(request: Request) -> str | None:
    return request.app.state.operator_token


def require_operator(request: Request) -> None:
    """A dependency: with an operator token set, the request must present it."""
    expected = operator_token(request)
    if expected is not None:
        check_bearer(request, expected, "this server (open the page with ?token=<operator token>)")


def is_operator(request: Request) -> bool:
    """The request presents the operator token (never true when none is set)."""
    expected, given = operator_token(request), bearer(request)
    return expected is not None and given is not None and same_secret(given, expected)


def default_hosts(bind_host: str | None = None) -> list[str]:
    """The Host names a server bound to `bind_host` answers by default: the loopback names and the
    bind address itself (not a wildcard address: serving on 0.0.0.0 needs --allowed-hosts)."""
    hosts = list(LOOPBACK_HOSTS)
    if bind_host and bind_host not in ANY_ADDRESS:
        name = f"[{bind_host}]" if ":" in bind_host and not bind_host.startswith("[") else bind_host
        if name.lower() not in hosts:
            hosts.append(name.lower())
    return hosts


def clip(text: str, limit: int = ECHO_MAX_CHARS) -> str:
    """At most `limit` characters of `text`, marked when cut."""
    return text if len(text) <= limit else text[:limit] + f"… ({len(text)} characters)"


def quote(value: object) -> str:
    """A short prefix of any input value, as JSON (what a 422 may show of it)."""
    try:
        text = json.dumps(value, default=str, allow_nan=True)
    except (TypeError, ValueError, RecursionError):
        text = type(value).__name__
    return clip(text)


def validation_errors(errors: Sequence[dict]) -> list[dict]:
    """pydantic's errors, each with its input as a short quoted prefix, location parts and message
    clipped, and at most MAX_ERRORS_LISTED of them (then a count of the rest)."""
    listed = [{"type": str(e.get("type", "")),
               "loc": [p if isinstance(p, int) else clip(str(p)) for p in list(e.get("loc", ()))[:8]],
               "msg": clip(str(e.get("msg", "")), 200), "input": quote(e.get("input"))} for e in errors[:MAX_ERRORS_LISTED]]
    if len(errors) > MAX_ERRORS_LISTED:
        listed.append({"type": "more", "loc": [], "msg": f"{len(errors) - MAX_ERRORS_LISTED} more errors", "input": ""})
    return listed


class BodyLimit:
    """Pure ASGI: a request whose Content-Length is over `max_bytes` is answered 413 before any of
    its body is read; one without a length (chunked) is read up to the limit, then refused the
    same way, and otherwise handed on as received."""

    def __init__(self, app: ASGIApp, max_bytes: int = MAX_BODY_BYTES):
        self.app, self.max_bytes = app, max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        lengths = [v for k, v in scope.get("headers", ()) if k.lower() == b"content-length"]
        if lengths:
            if len(lengths) > 1 or not lengths[0].strip().isdigit():
                return await self._refuse(send, 400, "bad Content-Length")
            if int(lengths[0]) > self.max_bytes:
                return await self._refuse(send, 413, f"request body over {self.max_bytes} bytes")
            return await self.app(scope, receive, send)  # the server reads no more than it declares
        held: list[Message] = []
        size = 0
        while True:
            message = await receive()
            held.append(message)
            if message["type"] != "http.request":
                break  # the client went away: the app hears it
            size += len(message.get("body", b""))
            if size > self.max_bytes:
                return await self._refuse(send, 413, f"request body over {self.max_bytes} bytes")
            if not message.get("more_body", False):
                break

        async def replay() -> Message:
            return held.pop(0) if held else await receive()

        await self.app(scope, replay, send)

    @staticmethod
    async def _refuse(send: Send, status: int, detail: str) -> None:
        body = json.dumps({"detail": detail}).encode()
        await send({"type": "http.response.start", "status": status,
                    "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()),
                                (b"connection", b"close")]})
        await send({"type": "http.response.body", "body": body})


def install(app: FastAPI, operator: str | None, allowed_hosts: Sequence[str], allowed_origins: Sequence[str],
            max_body_bytes: int = MAX_BODY_BYTES) -> None:
    """The access model on `app`: from the outside in, the Host check, CORS (only with origins),
    the body limit; the operator token on `app.state` for the routes' dependencies."""
    app.state.operator_token = operator or None
    app.add_middleware(BodyLimit, max_bytes=max_body_bytes)
    if allowed_origins:
        app.add_middleware(CORSMiddleware, allow_origins=list(allowed_origins), allow_methods=["GET", "POST", "DELETE"],
                           allow_headers=["Authorization", "Content-Type"], allow_credentials=False)
    app.add_middleware(TrustedHostMiddleware, allowed_hosts=list(allowed_hosts), www_redirect=False)
