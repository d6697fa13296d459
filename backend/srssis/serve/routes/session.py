"""Live sessions over HTTP: signalling (the server's offer, the browser's answer), closing, the
frames as sent, and the list."""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter, HTTPException
from fastapi.responses import Response
from pydantic import BaseModel, ConfigDict, Field
from starlette.concurrency import run_in_threadpool

from srssis.serve.protocol import PROTOCOL
from srssis.serve.routes import Catalog, Sessions
from srssis.serve.session import LiveSession, SessionManager, SessionOptions, SessionRequest
from srssis.stream.sample_io import png_bytes

router = APIRouter()


class AnswerRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")
    sdp: str = Field(max_length=PROTOCOL["limits"]["session"]["answer_sdp_max_length"])
    type: Literal["answer"]


def _session(sessions: SessionManager, session_id: str) -> LiveSession:
    session = sessions.get(session_id)
    if session is None:
        raise HTTPException(status_code=404, detail=f"no session {session_id!r}")
    return session


@router.post("/api/session")
async def open_session(body: SessionRequest, catalog: Catalog, sessions: Sessions) -> dict:
    """Signalling, step 1: a session and the server's SDP offer (video track + data channel)."""
    path = await run_in_threadpool(catalog.path, body.scene)
    if sessions.full():
        raise HTTPException(status_code=503, detail=f"too many live sessions ({sessions.max_sessions}); try again later")
    session, sdp = await sessions.open(SessionOptions.from_request(body, path))
    return {"session": session.id, "sdp": sdp, "type": "offer"}


@router.post("/api/session/{session_id}/answer", status_code=204)
async def answer_session(session_id: str, body: AnswerRequest, sessions: Sessions) -> None:
    """Signalling, step 2: the browser's answer; the session then lives on the peer connection."""
    session = _session(sessions, session_id)
    try:
        await session.accept(body.sdp)
    except Exception as exc:  # aiortc raises ValueError and others on SDP it cannot use
        await session.close()
        raise HTTPException(status_code=400, detail=f"unusable answer: {type(exc).__name__}: {exc}"[:300]) from None


@router.delete("/api/session/{session_id}", status_code=204)
async def close_session(session_id: str, sessions: Sessions) -> None:
    await _session(sessions, session_id).close()


@router.get("/api/session/{session_id}/frames/{seq}")
def sent_frame(session_id: str, seq: int, sessions: Sessions) -> Response:
    """One of a session's last frames exactly as it went into the video encoder (PNG): what the
    client's decoded frame must equal."""
    session = sessions.get(session_id)
    image = session.sent_image(seq) if session is not None else None
    if image is None:
        raise HTTPException(status_code=404, detail=f"no frame {seq} of session {session_id!r} kept")
    return Response(png_bytes(image), media_type="image/png")


@router.get("/api/sessions")
def list_sessions(sessions: Sessions) -> list[dict]:
    return sessions.summary()
