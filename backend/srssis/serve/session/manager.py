"""The live sessions of one server: the only owner of the sessions by id. A session removes
itself through the callback it is given; everything else asks here."""

from __future__ import annotations

import asyncio

from srssis.serve import protocol
from srssis.serve.security import new_token
from srssis.serve.session.live import LiveSession
from srssis.serve.session.memory import Releaser
from srssis.serve.session.options import SessionOptions
from srssis.serve.session.cost import CostMemory


MAX_SESSIONS_PER_CLIENT = 8  # live sessions one client address may hold at once


class SessionManager:
    def __init__(self, service, max_sessions: int | None = None, session_factory=LiveSession,
                 max_per_client: int | None = None):
        self.service = service
        self.max_sessions = max_sessions or protocol.PROTOCOL["limits"]["max_sessions"]
        self.max_per_client = max_per_client or MAX_SESSIONS_PER_CLIENT
        self._clients: dict[str, str] = {}  # session id -> the address that opened it (its quota)
        self.session_factory = session_factory  # (options, service, on_closed) -> a session
        self._sessions: dict[str, LiveSession] = {}
        self._tokens: dict[str, str] = {}  # session id -> its owner's secret (README "Security")
        self.memory = Releaser()  # a closed session's memory goes back to the system (memory.py)
        self.costs = CostMemory()  # what a new session's first frame may cost (scheduler.py)

    def __len__(self) -> int:
        return len(self._sessions)

    def full(self) -> bool:
        return len(self._sessions) >= self.max_sessions

    def full_for(self, client: str) -> bool:
        """Whether `client` (an address) holds its quota of sessions."""
        return sum(1 for c in self._clients.values() if c == client) >= self.max_per_client

    def get(self, session_id: str) -> LiveSession | None:
        return self._sessions.get(session_id)

    def token(self, session_id: str) -> str | None:
        """The secret of a session, given once to whoever opened it (srssis.serve.security)."""
        return self._tokens.get(session_id)

    def summary(self) -> list[dict]:
        return [s.summary() for s in self._sessions.values()]

    async def open(self, options: SessionOptions, client: str | None = None) -> tuple[LiveSession, str]:
        """A new session and its SDP offer; `client`: whose quota it counts against."""
        session = self.session_factory(options, self.service, on_closed=self._forget, costs=self.costs)
        if client is not None:
            self._clients[session.id] = client
        self._tokens[session.id] = new_token()  # before the session can be found
        self._sessions[session.id] = session
        try:
            return session, await session.offer()
        except BaseException:
            await session.close()
            raise

    def _forget(self, session: LiveSession) -> None:
        self._sessions.pop(session.id, None)
        self._tokens.pop(session.id, None)
        self._clients.pop(session.id, None)
        self.memory.soon()

    async def close_all(self) -> None:
        await asyncio.gather(*(s.close() for s in list(self._sessions.values())), return_exceptions=True)
        self.memory.cancel()
