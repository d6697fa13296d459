"""Giving a closed session's memory back (docs/soak.md). 100 connect/disconnect cycles took a
server from 279 to 421 MB, still 421 MB after 20 s idle; the soak (50 cycles beside 4 moving
clients) grew it by 82 MB. Three things held it:

- the session itself, for 30 s after it closed: a `loop.call_later` connect timeout kept a bound
  method of it, and with it its encoder, its last frames and its whole aiortc peer connection
  (13 closed sessions alive after 40 quick cycles). The timeout is now the session's watchdog
  task, cancelled on close;
- reference cycles: the peer's callbacks are the session's bound methods, and aiortc's objects
  form cycles of their own, so a closed session (x264 context and all) waited for the cyclic
  collector, which may not run for a long while. `Peer.close()` now lets go of every callback
  and listener: the session and its encoder are freed the moment it closes; only aiortc's own
  objects are left to the collector;
- freed native memory that glibc's malloc kept: with no session object left at all, RSS still
  grew by about 0.6 MB a cycle (x264, SRTP and DTLS buffers, allocated and freed in several
  threads, each with its own malloc arena), and `malloc_trim(0)` gave all of it back.

So within `RELEASE_DELAY_S` of sessions closing, `release()` runs one full collection (for
aiortc's cycles) and then `malloc_trim(0)`, where the C library has it (glibc). A full collection
holds the event loop for 120-160 ms here (the trim, under 1 ms), hence at most one per
`RELEASE_DELAY_S`, however many sessions close. The soak now ends within 1 MB of its start."""

from __future__ import annotations

import asyncio
import ctypes
import ctypes.util
import gc
import logging
import time

log = logging.getLogger(__name__)

RELEASE_DELAY_S = 10.0


def _malloc_trim():
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        trim = libc.malloc_trim
    except (OSError, AttributeError):  # not glibc (musl, macOS): nothing to trim
        return None
    trim.argtypes, trim.restype = [ctypes.c_size_t], ctypes.c_int
    return trim


MALLOC_TRIM = _malloc_trim()


def release() -> float:
    """Collects reference cycles and returns free heap pages to the system; the milliseconds it took."""
    t0 = time.perf_counter()
    gc.collect()
    if MALLOC_TRIM is not None:
        MALLOC_TRIM(0)
    return 1000 * (time.perf_counter() - t0)


class Releaser:
    """Runs `release` on the event loop `delay_s` after a session closes, at most once per
    `delay_s` however many close."""

    def __init__(self, delay_s: float = RELEASE_DELAY_S, release=release):
        self.delay_s, self.release = delay_s, release
        self._handle: asyncio.TimerHandle | None = None
        self.runs = 0

    def soon(self) -> None:
        if self._handle is not None:
            return  # one is due: it will see this session gone too
        try:
            loop = asyncio.get_running_loop()
        except RuntimeError:
            return
        self._handle = loop.call_later(self.delay_s, self._run)

    def _run(self) -> None:
        self._handle = None
        self.runs += 1
        ms = self.release()
        log.debug("closed sessions' memory released in %.0f ms", ms)

    def cancel(self) -> None:
        if self._handle is not None:
            self._handle.cancel()
            self._handle = None
