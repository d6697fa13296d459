"""Live sessions over HTTP: signalling (the server's offer, the browser's answer), closing, a
session's state and its frames as sent, and the counts. A session belongs to whoever opened it:
every call for it carries the secret `token` that opening it answered with (README "Security")."""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter, HTTPException, Request
from fastapi.responses import Response
from pydantic import BaseModel, ConfigDict, Field
from starlette.concurrency import run_in_threadpool

from srssis.serve.protocol import PROTOCOL
from srssis.serve.routes import OPERATOR, Catalog, Sessions, client_address
from srssis.serve.security import check_bearer, clip, is_operator
from srssis.serve.session import LiveSession, SessionManager, SessionOptions, SessionRequest
from srssis.stream.sample_io import png_bytes

router = APIRouter()


class AnswerRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")
    sdp: str = Field(max_length=PROTOCOL["limits"]["session"]["answer_sdp_max_length"])
    type: Literal["answer"]


def _owned(request: Request, sessions: SessionManager, session_id: str) -> LiveSession:
    """The session, for its owner only: 404 if there is none, 401 without a token, 403 with a
    wrong one (nothing about the session changes before this has passed)."""
    session, token = sessions.get(session_id), sessions.token(session_id)
    if session is None or token is None:
        raise HTTPException(status_code=404, detail=f"no session {clip(session_id)!r}")
    check_bearer(request, token, f"session {session_id}")
    return session


@router.post("/api/session", dependencies=[OPERATOR])
async def open_session(body: SessionRequest, request: Request, catalog: Catalog, sessions: Sessions) -> dict:
    """Signalling, step 1: a session, its secret and the server's SDP offer (video track + data channel)."""
    path = await run_in_threadpool(catalog.path, body.scene)
    if sessions.full():
        raise HTTPException(status_code=503, detail=f"too many live sessions ({sessions.max_sessions}); try again later",
                            headers={"Retry-After": str(PROTOCOL["limits"]["session"]["retry_after_s"])})
    client = client_address(request)
    if sessions.full_for(client):
        raise HTTPException(status_code=429, detail=f"this client has {sessions.max_per_client} live sessions open; close one first",
                            headers={"Retry-After": "5"})
    session, sdp = await sessions.open(SessionOptions.from_request(body, path), client=client)
    return {"session": session.id, "token": sessions.token(session.id), "sdp": sdp, "type": "offer"}


@router.post("/api/session/{session_id}/answer", status_code=204)
async def answer_session(session_id: str, body: AnswerRequest, request: Request, sessions: Sessions) -> None:
    """Signalling, step 2: the owner's answer; the session then lives on the peer connection."""
    session = _owned(request, sessions, session_id)
    try:
        await session.accept(body.sdp)
    except Exception as exc:  # aiortc raises ValueError and others on SDP it cannot use
        await session.close()
        raise HTTPException(status_code=400, detail=clip(f"unusable answer: {type(exc).__name__}: {exc}", 300)) from None


@router.delete("/api/session/{session_id}", status_code=204)
async def close_session(session_id: str, request: Request, sessions: Sessions) -> None:
    await _owned(request, sessions, session_id).close()


@router.get("/api/session/{session_id}")
def session_state(session_id: str, request: Request, sessions: Sessions) -> dict:
    """The session as the server sees it (frames sent, connection state), for its owner."""
    return _owned(request, sessions, session_id).summary()


@router.get("/api/session/{session_id}/frames/{seq}")
def sent_frame(session_id: str, seq: int, request: Request, sessions: Sessions) -> Response:
    """One of a session's last frames exactly as it went into the video encoder (PNG): what the
    client's decoded frame must equal."""
    image = _owned(request, sessions, session_id).sent_image(seq)
    if image is None:
        raise HTTPException(status_code=404, detail=f"no frame {seq} of session {session_id!r} kept")
    return Response(png_bytes(image), media_type="image/png")


@router.get("/api/sessions")
def list_sessions(request: Request, sessions: Sessions) -> dict:
    """How many sessions there are, by connection state; their ids and details only for the operator."""
    listed = sessions.summary()
    states: dict[str, int] = {}
    for s in listed:
        states[s.get("state", "unknown")] = states.get(s.get("state", "unknown"), 0) + 1
    counts = {"count": len(listed), "max": sessions.max_sessions, "states": states}
    return {**counts, "sessions": listed} if is_operator(request) else counts
