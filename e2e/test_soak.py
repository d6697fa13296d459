"""The soak, bounded for CI (about a minute): 4 Chromium clients moving their cameras while a
fifth opens and closes 20 sessions one after another, against a server process of its own
(srssis.bench.soak; `srssis soak --minutes N` runs a longer one by hand, docs/soak.md). After a
warm-up under the same load, the server must come back to where it was once every session has
closed: RSS within 20 MB, threads no more than its fixed-size pools may still add, open files no
more, no session listed. Before, 100 cycles took RSS from 279 to 421 MB, still 421 MB after 20 s
idle."""

import json

import pytest

from srssis.bench.harness import serve_process
from srssis.bench.soak import run_soak
from srssis.serve.app import IO_THREADS
from srssis.serve.session.live import ENCODE_THREADS

FD_JITTER = 2
MAX_GROWTH_MB = 20.0
CYCLES = 20  # a leak of the size once seen (1.4 MB a cycle) shows as 28 MB
# Thread pools that never shrink (the encoder's, and the loop's default executor) may reach their
# size only under the soak, not in the shorter warm-up: 14 threads after the warm-up against 17
# after the soak was seen once on a slow machine (a rerun: 17 and 17, py-spy naming the pools'
# threads asyncio_0, asyncio_1, srssis-encode_0, srssis-encode_1). A leak of one per session
# would show as CYCLES.
POOL_THREADS = ENCODE_THREADS + IO_THREADS


@pytest.mark.slow
def test_memory_threads_and_fds_come_back_after_a_soak(browser, tmp_path):
    with serve_process(tmp_path / "serve.log") as (url, pid):
        result = run_soak(url, pid, browser, movers=4, warmup_s=12, cycles=CYCLES, log=print)
    print(result.markdown())
    (tmp_path / "soak.json").write_text(json.dumps(result.as_dict(), indent=2))
    soak = result.soak
    assert soak.cycles == CYCLES and not soak.failures, soak.failures
    assert all(frames > 0 for frames in soak.mover_frames), soak.mover_frames
    assert result.sessions_left == 0
    assert result.growth_mb <= MAX_GROWTH_MB, result.markdown()
    assert POOL_THREADS < CYCLES
    assert result.after.threads <= result.baseline.threads + POOL_THREADS, result.markdown()
    # a socket or two come and go with the HTTP requests of the moment (8 against 7 was seen once);
    # a leak of one per session would show as CYCLES
    assert result.after.fds <= result.baseline.fds + FD_JITTER, result.markdown()
