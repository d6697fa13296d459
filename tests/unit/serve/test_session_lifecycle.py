"""A session's life on a fake peer, with the shared limits shortened: released when its client
never answers or never sends a pose, kept while its transport lives (whatever the page's main
thread does), released when the transport falls silent; hostile messages answered without
ending it; and a closed session leaves nothing behind."""

import asyncio
import gc
import weakref
from functools import partial

import pytest
from test_protocol_hostile import HOSTILE
from test_session import POSE, FakePeer, FakeService, _options, _until

from srssis.serve.protocol import PROTOCOL
from srssis.serve.session import LiveSession, SessionManager, liveness
from srssis.serve.session.memory import Releaser


TIMEOUTS = ("answer_timeout_s", "open_timeout_s", "first_pose_timeout_s", "transport_timeout_s", "silence_timeout_s")


@pytest.fixture
def short_limits(monkeypatch):
    """Every timeout 0.4 s, checked every 0.05 s."""
    for key in TIMEOUTS:
        monkeypatch.setitem(PROTOCOL["limits"], key, 0.4)
    monkeypatch.setattr(liveness, "WATCH_INTERVAL_S", 0.05)


def _manager(make_sample) -> SessionManager:
    return SessionManager(FakeService(make_sample), max_sessions=2, session_factory=partial(LiveSession, peer_factory=FakePeer))


async def _live(manager, count=None):
    session, _ = await manager.open(_options())
    session.peer.count = count
    await session.accept("v=0 fake answer")
    session.peer.on_open()
    session.peer.on_message(POSE)
    return session


def test_an_unanswered_session_gives_its_slot_back(make_sample, short_limits, monkeypatch):
    for key in set(TIMEOUTS) - {"answer_timeout_s"}:
        monkeypatch.setitem(PROTOCOL["limits"], key, 60)

    async def scenario():
        manager = _manager(make_sample)
        session = await _live(manager)
        await manager.open(_options())  # never answered
        assert manager.full()
        await _until(lambda: len(manager) == 1, timeout=5)
        assert manager.get(session.id) is session and not manager.full()
        await manager.close_all()

    asyncio.run(scenario())


def test_a_session_whose_channel_opened_but_sent_no_pose_is_released(make_sample, short_limits):
    async def scenario():
        manager = _manager(make_sample)
        session, _ = await manager.open(_options())
        session.peer.count = 0
        await session.accept("v=0 fake answer")
        session.peer.on_open()
        for _ in range(10):  # pings and a live transport do not stand in for a pose
            session.peer.on_message('{"type": "ping"}')
            session.peer.count += 1
            await asyncio.sleep(0.05)
        await _until(lambda: session.closed, timeout=5)
        assert len(manager) == 0 and session.peer.closed

    asyncio.run(scenario())


def test_a_live_transport_keeps_a_silent_client_and_its_end_releases_it(make_sample, short_limits):
    async def scenario():
        manager = _manager(make_sample)
        session = await _live(manager, count=0)
        for _ in range(30):  # 1.5 s, nearly four timeouts, without a message: the page is busy
            session.peer.count += 1
            await asyncio.sleep(0.05)
        assert not session.closed and manager.get(session.id) is session
        # the browser is killed: its transport falls silent
        await _until(lambda: session.closed, timeout=5)
        assert len(manager) == 0

    asyncio.run(scenario())


def test_without_a_transport_counter_messages_keep_a_session(make_sample, short_limits):
    async def scenario():
        manager = _manager(make_sample)
        session = await _live(manager, count=None)
        for _ in range(20):
            session.peer.on_message('{"type": "ping"}')
            await asyncio.sleep(0.05)
        assert not session.closed
        await _until(lambda: session.closed, timeout=5)

    asyncio.run(scenario())


def test_hostile_messages_are_answered_and_the_session_goes_on(make_sample):
    async def scenario():
        manager = _manager(make_sample)
        session = await _live(manager)
        peer = session.peer
        await _until(lambda: len(peer.messages("frame")) >= 1)
        for raw, _ in HOSTILE.values():
            peer.on_message(raw)  # nothing raises into aiortc's receive loop
        errors = peer.messages("error")
        assert errors and len(errors) + session.errors.suppressed == len(HOSTILE)
        assert not session.closed
        frames = len(peer.messages("frame"))
        peer.on_message(POSE.replace('"seq": 0', '"seq": 1').replace("[-1.0", "[-0.5"))
        await _until(lambda: len(peer.messages("frame")) > frames)
        await manager.close_all()

    asyncio.run(scenario())


def test_a_fault_of_the_server_in_one_message_is_answered_not_raised(make_sample, monkeypatch):
    async def scenario():
        manager = _manager(make_sample)
        session = await _live(manager)
        monkeypatch.setattr(session.scheduler, "receive", lambda message: 1 / 0)
        await asyncio.sleep(1.1)  # a fresh error allowance
        session.peer.on_message('{"type": "ping"}')
        assert "could not handle" in session.peer.messages("error")[-1]["message"] and not session.closed
        await manager.close_all()

    asyncio.run(scenario())


def test_a_closed_session_leaves_nothing_behind(make_sample):
    """Before, a 30 s connect timer (loop.call_later) held every closed session, its encoder, its
    last frames and its peer connection for 30 s after it closed."""

    async def scenario():
        manager = _manager(make_sample)
        session = await _live(manager)
        await _until(lambda: len(session.peer.messages("frame")) >= 1)
        gone = weakref.ref(session)
        encoder = weakref.ref(session.video.encoder)
        await session.close()
        del session
        await asyncio.sleep(0.05)
        gc.collect()
        assert gone() is None and encoder() is None
        assert manager.memory._handle is not None  # the release is due
        manager.memory.cancel()

    asyncio.run(scenario())


def test_a_closed_session_is_freed_at_once_without_the_cyclic_collector(make_sample):
    """The real peer: once closed, nothing in aiortc's objects (reference cycles that only the
    cyclic collector frees) holds the session, its encoder or its frames any more."""

    async def scenario():
        manager = SessionManager(FakeService(make_sample), max_sessions=2)
        session, sdp = await manager.open(_options())
        assert "m=video" in sdp
        refs = weakref.ref(session), weakref.ref(session.video.encoder), weakref.ref(session.video)
        await session.close()
        del session
        for _ in range(5):
            await asyncio.sleep(0)
        manager.memory.cancel()
        return refs

    gc.collect()
    gc.disable()
    try:
        refs = asyncio.run(scenario())
        assert [ref() for ref in refs] == [None, None, None]
    finally:
        gc.enable()


def test_the_release_runs_once_a_little_after_a_burst_of_closes():
    async def scenario():
        runs = []
        releaser = Releaser(delay_s=0.1, release=lambda: runs.append(1) or 0.0)
        for _ in range(5):
            releaser.soon()
        await asyncio.sleep(0.3)
        assert runs == [1]
        releaser.soon()
        releaser.cancel()
        await asyncio.sleep(0.2)
        assert runs == [1]

    asyncio.run(scenario())
    assert Releaser().soon() is None  # outside a loop: nothing to schedule on, no error
