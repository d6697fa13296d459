"""What a session takes from a client, and gives back when the client misbehaves: at most so many
messages a second (beyond, the whole second's messages are ignored) and at most so many error
replies a second (the rest are only counted). Plain code with an injectable clock."""

from __future__ import annotations

import time
from typing import Callable

from srssis.serve.protocol import PROTOCOL

Clock = Callable[[], float]


class MessageRate:
    """Counts a client's messages per wall-clock second: `flooding()` is True for every message
    beyond `per_second` in the current second."""

    def __init__(self, per_second: int | None = None, clock: Clock = time.monotonic):
        self.per_second = per_second if per_second is not None else PROTOCOL["limits"]["max_messages_per_second"]
        self.clock = clock
        self.second, self.count = int(clock()), 0

    def flooding(self) -> bool:
        """Counts one message; True when it is over this second's limit."""
        now = int(self.clock())
        if now != self.second:
            self.second, self.count = now, 0
        self.count += 1
        return self.count > self.per_second


class ErrorLimiter:
    """At most `per_second` error messages back to a client (a token bucket that holds as many);
    the rest are only counted, in `suppressed`."""

    def __init__(self, per_second: float | None = None, clock: Clock = time.monotonic):
        self.per_second = per_second if per_second is not None else PROTOCOL["limits"]["errors_per_second"]
        self.clock = clock
        self.tokens, self.stamp, self.suppressed = self.per_second, clock(), 0

    def allow(self) -> bool:
        now = self.clock()
        self.tokens = min(self.per_second, self.tokens + (now - self.stamp) * self.per_second)
        self.stamp = now
        if self.tokens >= 1:
            self.tokens -= 1
            return True
        self.suppressed += 1
        return False
