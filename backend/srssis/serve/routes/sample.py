"""Still sample frames, rendered on request."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException
from starlette.concurrency import run_in_threadpool

from srssis import SrssisError
from srssis.render.service import SampleRequest, ServiceBusy, StillRequest, sample_response
from srssis.serve.routes import Catalog, Service

router = APIRouter()


@router.post("/api/sample")
async def sample(body: SampleRequest, catalog: Catalog, service: Service) -> dict:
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
