"""The live sessions of one server: the only owner of the sessions by id. A session removes
itself through the callback it is given; everything else asks here."""

from __future__ import annotations

import asyncio

from srssis.serve import protocol
from srssis.serve.session.live import LiveSession
from srssis.serve.session.options import SessionOptions


class SessionManager:
    def __init__(self, service, max_sessions: int | None = None, session_factory=LiveSession):
        self.service = service
        self.max_sessions = max_sessions or protocol.PROTOCOL["limits"]["max_sessions"]
        self.session_factory = session_factory  # (options, service, on_closed) -> a session
        self._sessions: dict[str, LiveSession] = {}

    def __len__(self) -> int:
        return len(self._sessions)

    def full(self) -> bool:
        return len(self._sessions) >= self.max_sessions

    def get(self, session_id: str) -> LiveSession | None:
        return self._sessions.get(session_id)

    def summary(self) -> list[dict]:
        return [s.summary() for s in self._sessions.values()]

    async def open(self, options: SessionOptions) -> tuple[LiveSession, str]:
        """A new session and its SDP offer."""
        session = self.session_factory(options, self.service, on_closed=self._forget)
        self._sessions[session.id] = session
        try:
            return session, await session.offer()
        except BaseException:
            await session.close()
            raise

    def _forget(self, session: LiveSession) -> None:
        self._sessions.pop(session.id, None)

    async def close_all(self) -> None:
        await asyncio.gather(*(s.close() for s in list(self._sessions.values())), return_exceptions=True)
