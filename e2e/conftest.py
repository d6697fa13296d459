"""End-to-end fixtures: the real server (uvicorn in a subprocess) and real headless Chromium."""

from pathlib import Path

import pytest

from srssis.bench.harness import chromium, running_server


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
