"""When a session ends on its own, decided by plain code with an injectable clock: each of its first
steps has a deadline (shared/protocol.json `limits`), so that a client that never answers, never
connects or never sends a pose gives its slot back within seconds; once it is live, it stays open
for as long as its peer's transport shows signs of life, however long the page's main thread stalls.

The signs of life, measured with Chromium 156 here (a probe hooked into aioice's datagram handling;
docs/soak.md): Chromium sends an ICE check (an authenticated STUN binding request) on the selected
pair every 2.5–2.7 s and an RTCP receiver report for the video every 0.4–1.5 s, both from its
network and worker threads, so both kept coming, on time, through a 9 s busy loop on the page's
main thread; it also answers the server's own consent checks (every 4–6 s). After its process is
killed, nothing more arrives. `transport_count` (srssis.serve.rtc_compat.transport_activity)
counts all three; any change in it, or any message on the data channel (the page's pings
included), counts as the peer being there. Where the transport cannot be read (an aiortc without
the hook), only the data channel's messages count, with the longer `silence_timeout_s`.

The server's own event loop may stall too (a long render holding the GIL, a busy machine): the
datagrams that arrived meanwhile are only counted once it runs again, so time during which the
watchdog itself could not run is not counted as the peer's silence."""

from __future__ import annotations

import time
from typing import Callable

from srssis.serve.protocol import PROTOCOL

WATCH_INTERVAL_S = 0.5
STAGES = ("offered", "answered", "open", "live")


class Watchdog:
    """One session's stage and the last signs of life of its peer. `check()`, called every
    `interval` seconds, names the reason to close the session, or None."""

    def __init__(self, limits: dict | None = None, clock: Callable[[], float] = time.monotonic,
                 interval: float | None = None):
        self.limits = limits if limits is not None else PROTOCOL["limits"]
        self.clock, self.interval = clock, interval if interval is not None else WATCH_INTERVAL_S
        now = clock()
        self.stage, self.since = "offered", now  # the stage and when it began
        self.last_heard = now  # the last message on the data channel
        self.last_moved = now  # the last change of the transport's counter
        self.count: int | None = None
        self.last_tick = now

    def _enter(self, stage: str) -> None:
        if STAGES.index(stage) > STAGES.index(self.stage):
            self.stage, self.since = stage, self.clock()

    def answered(self) -> None:
        self._enter("answered")

    def opened(self) -> None:
        """The data channel is open: the client's first pose is due."""
        self._enter("open")

    def heard(self, pose: bool = False) -> None:
        """A message came on the data channel (a pose: the session is live)."""
        self.last_heard = self.clock()
        if pose:
            self._enter("live")

    def check(self, transport_count: int | None = None) -> str | None:
        now = self.clock()
        stalled = now - self.last_tick - self.interval
        if stalled > self.interval:  # the loop did not run: what arrived meanwhile is not counted yet
            self.last_heard += stalled
            self.last_moved += stalled
        self.last_tick = now
        if transport_count is not None and transport_count != self.count:
            self.count, self.last_moved = transport_count, now
        limits, waited = self.limits, now - self.since
        if self.stage == "offered" and waited > limits["answer_timeout_s"]:
            return f"no answer within {limits['answer_timeout_s']} s"
        if self.stage == "answered" and waited > limits["open_timeout_s"]:
            return f"not connected within {limits['open_timeout_s']} s of its answer"
        if self.stage == "open" and waited > limits["first_pose_timeout_s"]:
            return f"no pose within {limits['first_pose_timeout_s']} s of its channel opening"
        if self.stage != "live":
            return None
        if transport_count is None:  # the data channel's messages only
            silent = now - self.last_heard
            return f"silent for {silent:.1f} s" if silent > limits["silence_timeout_s"] else None
        silent = now - max(self.last_heard, self.last_moved)
        return f"transport silent for {silent:.1f} s" if silent > limits["transport_timeout_s"] else None
