"""The order of all render work, as plain code (no threads, no Mitsuba, an injectable clock).

Two kinds of work wait here: live jobs (one sample frame of a session: one step each) and stills
(POST /api/sample: one step per progressive pass, so other work can run between its passes).

- **Live before stills, stills never starved**: while live sessions are active (a live job
  waiting, or one seen in the last `live_gap_s`: the time a session takes to encode and send a
  frame and ask for the next), stills get `still_share` of the wall time, live sessions the rest.
  A still pass of d seconds run while sessions were active holds the stills back for
  d·(1 − share)/share seconds; a still that arrives beside active sessions is held `live_gap_s`
  first. While held, live jobs run as they come; once the hold is over, the still's next pass goes
  before waiting live jobs (which then wait for one pass: at most STILL_PASS_COST path samples).
  Wall time, not render time: a session's frame is mostly encoding and sending, so its render
  time alone would starve the stills.
- **Sessions round-robin**: live jobs are queued per owner (the session); the owner served goes to
  the back, so a session's next job waits behind every other session's pending job. The sessions
  active now (a job asked for in the last `live_gap_s`) are counted, for each one's share of the
  render threads (srssis.serve.session.scheduler).
- **Stills first come first served**, one pass at a time; a still keeps its place between passes.

The queue decides only the order; the service (srssis.render.service) runs each step, measures it
and reports back with `ran()`.
"""

from __future__ import annotations

import time
from collections import OrderedDict, deque
from dataclasses import dataclass, field
from typing import Callable

STILL_SHARE = 0.2  # of the wall time, for stills, while live sessions are active
LIVE_GAP_S = 1.0  # a session that asked for a frame this recently is still active


@dataclass(eq=False)
class Work:
    """One thing to render: `live` (a session's job, one step) or a still (a step per pass).
    `owner`: the session (live) or the client (stills), None for neither."""

    live: bool
    owner: str | None = None
    running: bool = False
    cancelled: bool = False
    payload: object = field(default=None, repr=False)  # what the service runs


class WorkQueue:
    def __init__(self, still_share: float = STILL_SHARE, live_gap_s: float = LIVE_GAP_S,
                 clock: Callable[[], float] = time.monotonic):
        if not 0 < still_share <= 1:
            raise ValueError(f"still_share {still_share} is not in (0, 1]")
        self.still_share, self.live_gap_s, self.clock = still_share, live_gap_s, clock
        self._live: OrderedDict[str | None, deque[Work]] = OrderedDict()
        self._stills: list[Work] = []
        self._last_live = float("-inf")
        self._owner_asked: dict[str | None, float] = {}  # live owner -> when it last asked for a job
        self.hold_until = float("-inf")  # stills wait for live sessions until then

    # --- what is here ---------------------------------------------------------------------------
    @property
    def live_count(self) -> int:
        return sum(len(q) for q in self._live.values())

    @property
    def still_count(self) -> int:
        return len(self._stills)

    def active_owners(self, counting: str | None = None) -> int:
        """Live owners with a job here or one asked for in the last `live_gap_s`, and `counting`
        (a session about to ask for its first)."""
        now = self.clock()
        for owner, asked in list(self._owner_asked.items()):
            if now - asked >= self.live_gap_s and owner not in self._live:
                del self._owner_asked[owner]
        return len(self._owner_asked) + (counting is not None and counting not in self._owner_asked)

    def stills_of(self, owner: str | None) -> int:
        return sum(1 for w in self._stills if w.owner == owner)

    def __contains__(self, work: Work) -> bool:
        return work in self._stills or any(work in q for q in self._live.values())

    def works(self) -> list[Work]:
        return [*self._stills, *(w for q in self._live.values() for w in q)]

    # --- in and out -----------------------------------------------------------------------------
    def add(self, work: Work) -> None:
        if work.live:
            self._live.setdefault(work.owner, deque()).append(work)
            self._last_live = self._owner_asked[work.owner] = self.clock()
        else:
            now = self.clock()
            if self._live_active(now):  # beside sessions: they go first for a while
                self.hold_until = max(self.hold_until, now + self.live_gap_s)
            self._stills.append(work)

    def remove(self, work: Work) -> bool:
        """Takes work out (a finished or cancelled still, a live job taken to run); False if absent."""
        if work in self._stills:
            self._stills.remove(work)
            return True
        queue = self._live.get(work.owner)
        if queue is not None and work in queue:
            queue.remove(work)
            if not queue:
                del self._live[work.owner]
            return True
        return False

    def _live_active(self, now: float) -> bool:
        return bool(self._live) or now - self._last_live < self.live_gap_s

    def next(self) -> tuple[Work | None, float | None]:
        """What to run now: (work, None); or (None, seconds to wait before asking again, None: until
        something is added). A live job is taken out (it is one step); a still stays, marked by
        the caller as running, until it is finished (remove)."""
        now = self.clock()
        active = self._live_active(now)
        still = next((w for w in self._stills if not w.running), None)
        if still is not None and (not active or now >= self.hold_until):
            return still, None
        if self._live:
            owner, queue = next(iter(self._live.items()))
            work = queue.popleft()
            if queue:
                self._live.move_to_end(owner)  # round-robin: this session goes to the back
            else:
                del self._live[owner]
            return work, None
        if still is not None:  # held: until the hold ends, a session asks, or none is active
            return None, max(0.0, min(self.hold_until, self._last_live + self.live_gap_s) - now)
        return None, None

    def ran(self, work: Work, seconds: float) -> None:
        """A step of `work` took `seconds`: the share's accounting."""
        now = self.clock()
        if work.live:
            self._last_live = now
        elif self._live or now - seconds - self._last_live < self.live_gap_s:  # sessions active during the pass
            self.hold_until = now + seconds * (1 - self.still_share) / self.still_share
