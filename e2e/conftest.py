"""End-to-end fixtures: the real server (uvicorn in a subprocess) and real headless Chromium."""

import os
import signal
import subprocess
import sys
import time
import urllib.request
from contextlib import contextmanager
from pathlib import Path

import pytest

from srssis.bench.harness import chromium, free_port


@contextmanager
def running_server(log_path: Path, *args: str):
    """`srssis serve` in its own process group on a free port (loopback host candidates), its
    output in a file (a pipe nobody reads would fill and stall it)."""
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
                    raise RuntimeError(f"server did not start:\n{log_path.read_text()}")
                time.sleep(0.3)
        yield url
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=20)


def pytest_collection_modifyitems(config, items):
    here = Path(__file__).parent
    for item in items:
        if here in Path(item.fspath).parents:
            item.add_marker(pytest.mark.browser)


@pytest.fixture(scope="session")
def server(tmp_path_factory):
    with running_server(tmp_path_factory.mktemp("server") / "serve.log") as url:
        yield url


@pytest.fixture(scope="session")
def server_of_two(tmp_path_factory):
    """A server that takes two live sessions at most."""
    with running_server(tmp_path_factory.mktemp("server2") / "serve.log", "--max-sessions", "2") as url:
        yield url


@pytest.fixture(scope="session")
def browser(tmp_path_factory):
    with chromium(tmp_path_factory.mktemp("chromium-profile")) as context:
        yield context


@pytest.fixture
def page(browser):
    p = browser.new_page()
    errors = []
    p.on("pageerror", lambda e: errors.append(str(e)))
    yield p
    p.close()
    assert not errors, errors
