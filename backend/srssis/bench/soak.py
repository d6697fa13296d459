"""A soak of the live service: Chromium pages moving their cameras while another page opens and
closes sessions one after another, against one `srssis serve` process whose memory (RSS),
threads, open files and sessions are sampled from /proc and GET /api/sessions. After a warm-up
under the same load, everything is closed; the server must come back to where it was: RSS within
a few MB, threads and fds at most as many, no session left. `srssis soak --minutes N` by hand
(docs/soak.md); e2e/test_soak.py runs a bounded one."""

from __future__ import annotations

import json
import os
import time
import urllib.request
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable
from urllib.parse import urlencode


PAGE_QUERY = {"scene": "cornell", "width": 96, "height": 64, "scale": 4, "ui": 0, "auto": 0, "rate": 8, "maxspp": 64}
FIRST_FRAME_TIMEOUT_S = 30.0
SETTLE_TIMEOUT_S = 30.0
# After the last session closed, a quiet spell with one request a second before measuring: the
# server's memory release (serve/session/memory.py) runs within 10 s, and the worker threads of
# its synchronous routes (AnyIO's, idle for 10 s) are let go one by one as later requests come.
QUIET_S = 15.0


@dataclass
class Usage:
    rss_mb: float
    threads: int
    fds: int


def usage(pid: int) -> Usage:
    """A process's resident memory, threads and open file descriptors (Linux /proc)."""
    rss_kb = next(int(line.split()[1]) for line in Path(f"/proc/{pid}/status").read_text().splitlines() if line.startswith("VmRSS:"))
    return Usage(round(rss_kb / 1024, 1), len(os.listdir(f"/proc/{pid}/task")), len(os.listdir(f"/proc/{pid}/fd")))


def session_count(url: str) -> int:
    """How many live sessions the server lists (a count, or a list of them)."""
    with urllib.request.urlopen(url + "/api/sessions", timeout=10) as r:
        listed = json.loads(r.read())
    return int(listed["count"]) if isinstance(listed, dict) else len(listed)


def open_page(context, url: str, query: dict | None = None):
    page = context.new_page()
    page.goto(f"{url}/?" + urlencode({**PAGE_QUERY, **(query or {})}))
    page.evaluate("() => window.srssis.ready")
    return page


class Cycler:
    """One page that opens a session, waits for its first frame, closes it, and again."""

    START = ("() => { window.__soak = 'connecting'; window.srssis.connect()"
             ".then(() => { window.__soak = 'open'; }, (e) => { window.__soak = 'error: ' + e.message; }); }")

    def __init__(self, page):
        self.page, self.state, self.started = page, "idle", 0.0
        self.done, self.failures, self.first_frame_s = 0, [], []

    def step(self) -> None:
        now = time.monotonic()
        if self.state == "idle":
            self.page.evaluate(self.START)
            self.state, self.started = "connecting", now
            return
        state, matched = self.page.evaluate("() => [window.__soak, window.srssis.stats.framesMatched]")
        if state == "open" and matched >= 1:
            self.first_frame_s.append(round(now - self.started, 2))
            self.done += 1
        elif state.startswith("error") or now - self.started > FIRST_FRAME_TIMEOUT_S:
            self.failures.append(state if state.startswith("error") else f"no frame in {FIRST_FRAME_TIMEOUT_S:.0f} s")
        else:
            return
        self.page.evaluate("() => window.srssis.disconnect()")
        self.state = "idle"


def move(page, k: int) -> None:
    page.evaluate("(k) => { const c = window.srssis.getCamera(); c.matrixWorld[12] = 0.05 * Math.sin(0.7 * k);"
                  " window.srssis.setCamera(c); }", k)


@dataclass
class Phase:
    seconds: float
    cycles: int
    failures: list[str]
    first_frame_s: list[float]
    mover_frames: list[int]
    peak: Usage


@dataclass
class SoakResult:
    baseline: Usage
    after: Usage
    sessions_left: int
    warmup: Phase
    soak: Phase
    samples: list[dict] = field(default_factory=list)

    @property
    def growth_mb(self) -> float:
        return round(self.after.rss_mb - self.baseline.rss_mb, 1)

    def as_dict(self) -> dict:
        return {**asdict(self), "growth_mb": self.growth_mb}

    def markdown(self) -> str:
        b, a, s = self.baseline, self.after, self.soak
        ff = sorted(s.first_frame_s)
        median = ff[len(ff) // 2] if ff else None
        rows = [("", "RSS (MB)", "threads", "fds"), ("after the warm-up", b.rss_mb, b.threads, b.fds),
                ("peak under load", s.peak.rss_mb, s.peak.threads, s.peak.fds), ("after the soak, idle", a.rss_mb, a.threads, a.fds)]
        table = "\n".join("| " + " | ".join(str(c) for c in row) + " |" + ("\n|---|---|---|---|" if i == 0 else "") for i, row in enumerate(rows))
        return (f"{table}\n\nRSS growth {self.growth_mb:+.1f} MB over {s.cycles} connect/disconnect cycles "
                f"({len(s.failures)} failed) in {s.seconds:.0f} s beside {len(s.mover_frames)} moving clients "
                f"(frames received: {', '.join(map(str, s.mover_frames))}); first frame after connect: median {median} s, "
                f"max {ff[-1] if ff else None} s; sessions left: {self.sessions_left}.")


def _phase(url: str, pid: int, movers: list, cycler: Cycler, until: Callable[[float, int], bool], samples: list, t0: float) -> Phase:
    start, k, peak = time.monotonic(), 0, usage(pid)
    done0, failed0, ff0 = cycler.done, len(cycler.failures), len(cycler.first_frame_s)
    frames0 = [p.evaluate("() => window.srssis.stats.framesReceived") for p in movers]
    next_sample = start
    while not until(time.monotonic() - start, cycler.done - done0 + len(cycler.failures) - failed0):
        k += 1
        for page in movers:
            move(page, k)
        cycler.step()
        if time.monotonic() >= next_sample:
            now = usage(pid)
            peak = Usage(max(peak.rss_mb, now.rss_mb), max(peak.threads, now.threads), max(peak.fds, now.fds))
            samples.append({"t": round(time.monotonic() - t0, 1), **asdict(now), "sessions": session_count(url)})
            next_sample += 5.0
        time.sleep(0.15)
    while cycler.state != "idle":  # finish the cycle under way
        cycler.step()
        time.sleep(0.15)
    frames = [p.evaluate("() => window.srssis.stats.framesReceived") - f for p, f in zip(movers, frames0)]
    return Phase(round(time.monotonic() - start, 1), cycler.done - done0, cycler.failures[failed0:], cycler.first_frame_s[ff0:], frames, peak)


def _settle(url: str, pid: int, pages: list) -> tuple[Usage, int]:
    """Closes every session, waits until none is listed, then for the server's memory release."""
    for page in pages:
        page.evaluate("() => window.srssis.disconnect()")
    deadline = time.monotonic() + SETTLE_TIMEOUT_S
    while (left := session_count(url)) and time.monotonic() < deadline:
        time.sleep(0.5)
    quiet = time.monotonic() + QUIET_S
    while time.monotonic() < quiet:
        time.sleep(1.0)
        left = session_count(url)
    return usage(pid), left


def run_soak(url: str, pid: int, context, *, movers: int = 4, warmup_s: float = 20.0, cycles: int | None = 50,
             seconds: float | None = None, log: Callable[[str], None] = lambda line: None) -> SoakResult:
    """A warm-up of `warmup_s` under the soak's own load, then `cycles` connect/disconnect cycles
    (or as many as fit in `seconds`) beside `movers` moving clients, all against the server at
    `url` (process `pid`), pages in the Playwright browser `context`."""
    t0, samples = time.monotonic(), []
    moving = [open_page(context, url) for _ in range(movers)]
    cycler = Cycler(open_page(context, url))
    pages = [*moving, cycler.page]
    try:
        def connect_movers():
            for page in moving:
                page.evaluate("() => window.srssis.connect()")

        connect_movers()
        warmup = _phase(url, pid, moving, cycler, lambda t, n: t >= warmup_s, samples, t0)
        baseline, _ = _settle(url, pid, pages)
        log(f"warm-up: {warmup.cycles} cycles in {warmup.seconds:.0f} s; baseline {baseline}")
        connect_movers()
        done = (lambda t, n: n >= cycles) if seconds is None else (lambda t, n: t >= seconds)
        soak = _phase(url, pid, moving, cycler, done, samples, t0)
        log(f"soak: {soak.cycles} cycles ({len(soak.failures)} failed) in {soak.seconds:.0f} s; peak {soak.peak}")
        after, left = _settle(url, pid, pages)
        log(f"after: {after}, {left} sessions left")
        return SoakResult(baseline, after, left, warmup, soak, samples)
    finally:
        for page in pages:
            page.close()
