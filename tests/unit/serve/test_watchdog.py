"""A session's watchdog (srssis.serve.session.liveness) on a fake clock: the deadline of each first
step, and liveness from the transport's counter, the data channel as the last resort."""

import pytest

from srssis.serve.protocol import PROTOCOL
from srssis.serve.session.liveness import Watchdog

LIMITS = PROTOCOL["limits"]


class Clock:
    def __init__(self):
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


def _run(dog: Watchdog, clock: Clock, seconds: float, count=lambda t: None, heard=None) -> tuple[float, str] | None:
    """Checks every interval for `seconds`; (when, reason) of the first verdict, or None."""
    start = clock.t
    while clock.t - start < seconds:
        clock.t += dog.interval
        if heard is not None and heard(clock.t - start):
            dog.heard()
        reason = dog.check(count(clock.t - start))
        if reason is not None:
            return clock.t - start, reason
    return None


def _live(clock: Clock) -> Watchdog:
    dog = Watchdog(clock=clock)
    dog.answered()
    dog.opened()
    dog.heard(pose=True)
    return dog


def test_the_shared_limits_release_slots_within_ten_seconds():
    for key in ("answer_timeout_s", "open_timeout_s", "first_pose_timeout_s"):
        assert 0 < LIMITS[key] <= 10, key
    # a live session is released within 10 s of its peer going, with room for the watch interval
    assert LIMITS["transport_timeout_s"] + Watchdog().interval < 10


@pytest.mark.parametrize("stage,limit", [("offered", "answer_timeout_s"), ("answered", "open_timeout_s"), ("open", "first_pose_timeout_s")])
def test_each_first_step_has_its_deadline(stage, limit):
    clock = Clock()
    dog = Watchdog(clock=clock)
    if stage in ("answered", "open"):
        dog.answered()
    if stage == "open":
        dog.opened()
    # pings and a busy transport do not replace the step that is due
    when, reason = _run(dog, clock, 60, count=lambda t: int(t * 10), heard=lambda t: True)
    assert LIMITS[limit] < when <= LIMITS[limit] + dog.interval
    assert str(LIMITS[limit]) in reason


def test_each_step_restarts_the_clock_and_a_pose_makes_the_session_live():
    clock = Clock()
    dog = Watchdog(clock=clock)
    assert _run(dog, clock, LIMITS["answer_timeout_s"] - 1) is None
    dog.answered()
    assert _run(dog, clock, LIMITS["open_timeout_s"] - 1) is None
    dog.opened()
    dog.heard()  # a ping is not a pose
    assert _run(dog, clock, LIMITS["first_pose_timeout_s"] - 1) is None
    dog.heard(pose=True)
    assert dog.stage == "live"
    dog.answered()  # never back
    assert dog.stage == "live"


def test_a_live_transport_keeps_a_silent_page_open_however_long():
    """The page's main thread is blocked: no pings, no poses, but Chromium's network thread still
    sends ICE checks (every ~2.6 s) and RTCP reports (every ~1 s)."""
    clock = Clock()
    dog = _live(clock)
    assert _run(dog, clock, 120, count=lambda t: int(t / 2.6)) is None


def test_a_silent_transport_ends_the_session_within_its_timeout():
    clock = Clock()
    dog = _live(clock)
    gone_at = 30.0  # the browser is killed: its counter stops
    when, reason = _run(dog, clock, 60, count=lambda t: int(min(t, gone_at) / 2.6), heard=lambda t: t < gone_at and t % 2 < dog.interval)
    released_after = when - gone_at
    assert released_after <= LIMITS["transport_timeout_s"] + 2.6 + dog.interval and released_after < 10
    assert "transport silent" in reason


def test_without_a_transport_counter_the_channels_messages_decide():
    clock = Clock()
    dog = _live(clock)
    assert _run(dog, clock, 30, heard=lambda t: t % 2 < dog.interval) is None  # pings every 2 s
    when, reason = _run(dog, clock, 30)
    assert LIMITS["silence_timeout_s"] < when <= LIMITS["silence_timeout_s"] + 2 + dog.interval
    assert reason.startswith("silent")


def test_a_stalled_server_loop_is_not_the_peers_silence():
    """The event loop did not run for 20 s: what the peer sent meanwhile waits in the socket, so
    the first check after the stall does not close the session."""
    clock = Clock()
    dog = _live(clock)
    dog.check(5)
    clock.t += 20
    assert dog.check(5) is None
    # and a peer that really went is still released
    assert _run(dog, clock, 30, count=lambda t: 5) is not None
