"""The render workers: `GET /api/workers` (the operator's, when an operator token is set: it names
hosts and processes) lists them, with their device, scenes loaded and jobs done, and the render
queue; `/status` shows a summary of it (`summary`)."""

from __future__ import annotations

from fastapi import APIRouter

from srssis.serve.routes import Service

router = APIRouter()


@router.get("/api/workers")
def workers(service: Service) -> dict:
    return service.status()


def summary(status: dict) -> dict:
    """What the public /status page shows of it: counts and devices, no hosts or processes."""
    listed = status["workers"]
    return {"renderer": status["renderer"], "up": sum(w.get("state") == "up" for w in listed), "workers": len(listed),
            "devices": sorted({str(w.get("device")) for w in listed if w.get("device")}),
            "scenes": sorted({s for w in listed for s in w.get("scenes") or []}),
            "jobs": sum(w.get("jobs") or 0 for w in listed), **status["queue"]}
