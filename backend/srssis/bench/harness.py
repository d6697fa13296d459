"""The real parts for measurements and tests: the FastAPI app under uvicorn in a thread, `srssis
serve` in a process of its own, and Debian's Chromium driven by Playwright with the flags FACTS.md
found to work here."""

from __future__ import annotations

import os
import random
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.request
from contextlib import contextmanager
from pathlib import Path

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--no-sandbox", "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--no-first-run", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
    "--autoplay-policy=no-user-gesture-required",
    # WebRTC on loopback: both are needed, or ICE gathering hangs
    "--allow-loopback-in-peer-connection", "--disable-features=WebRtcHideLocalIpsWithMdns",
]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


RAY_WORKER_PORTS = range(10002, 20000)  # Ray's default min_worker_port..max_worker_port


def free_port_ray_leaves_alone() -> int:
    """A free loopback port that a local Ray instance will not take: `srssis serve --workers`
    starts Ray, which binds its own ports from the ephemeral range (and its workers' from
    RAY_WORKER_PORTS), before uvicorn binds the server's; a port from free_port() was once taken
    by one of Ray's gRPC servers in between, and the test's health check read HTTP/2 frames."""
    try:
        ephemeral_low = int(Path("/proc/sys/net/ipv4/ip_local_port_range").read_text().split()[0])
    except (OSError, ValueError, IndexError):
        ephemeral_low = 32768
    candidates = range(RAY_WORKER_PORTS.stop, max(RAY_WORKER_PORTS.stop + 1, ephemeral_low))
    for port in random.sample(candidates, min(len(candidates), 256)):
        with socket.socket() as s:
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                continue
            return port
    raise RuntimeError(f"no free port in {candidates.start}-{candidates.stop - 1}")


@contextmanager
def serving(default_scene: str = "cornell", ice_hosts: tuple[str, ...] = ("127.0.0.1",)):
    """The app on a free loopback port, for the duration of the block; yields its URL. Live
    sessions offer the given host candidates (loopback by default)."""
    import uvicorn

    from srssis.serve.app import create_app

    port = free_port()
    server = uvicorn.Server(uvicorn.Config(create_app(default_scene, ice_hosts=list(ice_hosts)), host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 60
    while not server.started:
        if not thread.is_alive() or time.monotonic() > deadline:
            raise RuntimeError("the server did not start")
        time.sleep(0.05)
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        server.should_exit = True
        thread.join(timeout=20)


@contextmanager
def chromium(profile: Path):
    """A persistent headless Chromium context in a fresh profile folder."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        context = pw.chromium.launch_persistent_context(str(profile), executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
        try:
            yield context
        finally:
            context.close()


@contextmanager
def serve_process(log_path: Path, *args: str):
    """`srssis serve` in its own process group on a free port, loopback host candidates; yields
    (url, pid)."""
    port = free_port()
    srssis = str(Path(sys.executable).with_name("srssis"))
    with open(log_path, "wb") as log:
        proc = subprocess.Popen([srssis, "serve", "--port", str(port), "--ice-hosts", "127.0.0.1", *args],
                                stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 120
        while True:
            try:
                urllib.request.urlopen(url + "/api/health", timeout=2)
                break
            except OSError:
                if proc.poll() is not None or time.monotonic() > deadline:
                    raise RuntimeError(f"server did not start:\n{log_path.read_text()}") from None
                time.sleep(0.3)
        yield url, proc.pid
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=30)


@contextmanager
def running_server(log_path: Path, *args: str):
    """`serve_process`, yielding only its URL."""
    with serve_process(log_path, *args) as (url, _pid):
        yield url
