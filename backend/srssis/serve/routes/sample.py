"""Still sample frames, rendered on request.

A still over the shared limits (size, spp, cost: pixels × spp) is refused at once (400), before
anything is loaded. One the renderer has no room for is a 503 and one beyond the client's quota of
stills in flight a 429, both with Retry-After; one that runs past its wall-time limit a 504. A
still whose client hangs up stops at its next pass: the request watches its connection while it
waits (an HTTP client gone is seen within DISCONNECT_POLL_S), and a cancelled request (server
shutdown) cancels its render the same way.
"""

from __future__ import annotations

import asyncio

from fastapi import APIRouter, HTTPException, Request
from fastapi.responses import Response
from starlette.concurrency import run_in_threadpool

from srssis import SrssisError
from srssis.render.service import (ClientBusy, RenderCancelled, RenderTimeout, SampleRequest, ServiceBusy, StillRequest,
                                   sample_response)
from srssis.serve.routes import Catalog, Service, client_address

router = APIRouter()

DISCONNECT_POLL_S = 0.25
CLIENT_GONE = 499  # nginx's "client closed request": nobody reads it, the log does


async def _while_connected(request: Request, work: "asyncio.Future"):
    """work's result, or None once the client has gone (work is then cancelled). The server
    cancels a request still waiting when it shuts down: a 503 then, if anyone still listens."""
    task = asyncio.ensure_future(work)
    try:
        while True:
            done, _ = await asyncio.wait({task}, timeout=DISCONNECT_POLL_S)
            if done:
                return task.result()
            if await request.is_disconnected():
                return None
    except asyncio.CancelledError:
        raise RenderCancelled("the server is shutting down") from None
    finally:
        if not task.done():
            task.cancel()  # the render stops at its next pass


@router.post("/api/sample")
async def sample(body: SampleRequest, request: Request, catalog: Catalog, service: Service):
    """One sample frame of a catalog scene: meta.json, encoded.png (as a data URL) and the mean
    irradiance, exactly as `srssis render` writes them for the same inputs."""
    try:
        StillRequest.from_body(body, "").check(service.max_cost)  # refused before any work
    except SrssisError as exc:
        raise HTTPException(status_code=400, detail=str(exc)) from None
    path = await run_in_threadpool(catalog.path, body.scene)  # 404; a built-in may be generated first
    try:
        frame = await _while_connected(request, service.render(StillRequest.from_body(body, path), owner=client_address(request)))
    except ClientBusy as exc:
        raise HTTPException(status_code=429, detail=str(exc), headers={"Retry-After": "2"}) from None
    except ServiceBusy as exc:
        raise HTTPException(status_code=503, detail=str(exc), headers={"Retry-After": "1"}) from None
    except RenderTimeout as exc:
        raise HTTPException(status_code=504, detail=str(exc)) from None
    except RenderCancelled as exc:
        raise HTTPException(status_code=503, detail=str(exc), headers={"Retry-After": "1"}) from None
    except SrssisError as exc:
        raise HTTPException(status_code=400, detail=str(exc)) from None
    if frame is None:
        return Response(status_code=CLIENT_GONE)
    return sample_response(frame)
