"""The order of render work (srssis.render.schedule), on a fake clock: live jobs before stills,
sessions round-robin, stills first come first served with a guaranteed share, never more."""

import pytest

from srssis.render.schedule import Work, WorkQueue


class Clock:
    def __init__(self):
        self.t = 1000.0

    def __call__(self):
        return self.t


def _queue(**kw):
    clock = Clock()
    return WorkQueue(clock=clock, **kw), clock


def _run(queue, clock, seconds):
    """Takes the next work, 'renders' it for `seconds`, reports it; a finished still is removed."""
    work, wait = queue.next()
    assert work is not None, wait
    work.running = True
    clock.t += seconds
    work.running = False
    queue.ran(work, seconds)
    return work


def test_live_jobs_go_before_a_waiting_still_and_sessions_take_turns():
    queue, clock = _queue(live_gap_s=1.0)
    queue.add(Work(live=True, owner="a", payload="a1"))  # a session is active
    still = Work(live=False, owner="10.0.0.9", payload="still")
    queue.add(still)  # it came before the other jobs
    for s, i in (("a", 2), ("a", 3), ("b", 1), ("c", 1)):
        queue.add(Work(live=True, owner=s, payload=f"{s}{i}"))
    order = [queue.next()[0].payload for _ in range(5)]
    # live first; round-robin, not first come first served: a's later jobs wait behind b's and c's
    assert order == ["a1", "b1", "c1", "a2", "a3"]
    assert queue.next() == (None, 1.0)  # the sessions are between frames: the still waits a moment
    clock.t += 1.0
    assert queue.next() == (still, None)


def test_a_session_that_asks_again_goes_behind_the_others():
    queue, clock = _queue()
    a1, b1 = Work(live=True, owner="a"), Work(live=True, owner="b")
    queue.add(a1)
    queue.add(b1)
    assert queue.next()[0] is a1
    a2 = Work(live=True, owner="a")
    queue.add(a2)  # a asks for its next frame while b still waits
    assert [queue.next()[0] for _ in range(2)] == [b1, a2]


def test_stills_are_first_come_first_served_and_keep_their_place_between_passes():
    queue, clock = _queue()
    first, second = Work(live=False, owner="x"), Work(live=False, owner="y")
    queue.add(first)
    queue.add(second)
    for _ in range(3):  # three passes of the first: it stays at the head
        assert _run(queue, clock, 1.0) is first
    queue.remove(first)
    assert _run(queue, clock, 1.0) is second
    assert queue.stills_of("y") == 1 and queue.stills_of("x") == 0


def test_without_live_sessions_stills_run_back_to_back():
    queue, clock = _queue()
    still = Work(live=False)
    queue.add(still)
    for _ in range(5):
        assert _run(queue, clock, 10.0) is still
    assert queue.hold_until == float("-inf")


@pytest.mark.parametrize("share", [0.25, 0.5])
def test_beside_a_busy_session_stills_get_their_share_of_the_wall_time_no_more_no_less(share):
    queue, clock = _queue(still_share=share)
    still = Work(live=False)
    queue.add(still)
    spent = {True: 0.0, False: 0.0}
    for _ in range(400):
        if not queue.live_count:
            queue.add(Work(live=True, owner="session"))  # a session that always wants a frame
        work, wait = queue.next()
        seconds = 0.1 if work.live else 1.0  # a still pass costs ten frames
        work.running = True
        clock.t += seconds
        work.running = False
        queue.ran(work, seconds)
        spent[work.live] += seconds
    fraction = spent[False] / (spent[False] + spent[True])
    assert fraction == pytest.approx(share, abs=0.05), spent


def test_a_held_still_waits_while_the_session_encodes_its_frame_then_takes_its_turn():
    queue, clock = _queue(still_share=0.25, live_gap_s=1.0)
    still = Work(live=False)
    queue.add(Work(live=True, owner="s"))
    assert _run(queue, clock, 0.1).live
    queue.add(still)  # beside an active session: held for a gap first
    assert queue.next() == (None, pytest.approx(1.0))  # the session is encoding and sending its frame
    for _ in range(10):
        queue.add(Work(live=True, owner="s"))
        assert _run(queue, clock, 0.1).live
    queue.add(Work(live=True, owner="s"))
    assert _run(queue, clock, 0.5) is still  # its turn, ahead of the waiting frame
    assert queue.hold_until == pytest.approx(clock.t + 1.5)  # three times the pass, at a share of 1/4
    assert _run(queue, clock, 0.1).live  # the frame asked for during the pass
    clock.t += 5.0  # the session went quiet
    assert queue.next() == (still, None)


def test_removed_work_is_gone():
    queue, clock = _queue()
    live, still = Work(live=True, owner="s"), Work(live=False)
    queue.add(live)
    queue.add(still)
    assert live in queue and queue.remove(live) and live not in queue and not queue.remove(live)
    assert queue.remove(still) and queue.next() == (None, None)


def test_the_sessions_active_now_are_those_with_a_job_or_one_asked_for_lately():
    queue, clock = _queue(live_gap_s=1.0)
    queue.add(Work(live=True, owner="a"))
    queue.add(Work(live=True, owner="b"))
    queue.add(Work(live=False, owner="client"))  # a still is no session
    assert queue.active_owners() == 2
    _run(queue, clock, 0.1)  # a's job taken and run: a is encoding, not gone
    assert queue.active_owners() == 2
    clock.t += 2.0  # a asked for nothing more; b's job still waits
    assert queue.active_owners() == 1
    assert queue.active_owners(counting="c") == 2 and queue.active_owners(counting="b") == 1  # c about to ask
