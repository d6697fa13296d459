"""A client's message and error-reply limits, on a fake clock."""

from srssis.serve.protocol import PROTOCOL
from srssis.serve.session.limits import ErrorLimiter, MessageRate


class Clock:
    def __init__(self, t: float = 100.0):
        self.t = t

    def __call__(self) -> float:
        return self.t


def test_messages_beyond_the_limit_in_one_second_are_flooding():
    clock = Clock(100.2)
    rate = MessageRate(3, clock)
    assert [rate.flooding() for _ in range(5)] == [False, False, False, True, True]
    clock.t = 100.99
    assert rate.flooding()  # still the same second
    clock.t = 101.0
    assert [rate.flooding() for _ in range(4)] == [False, False, False, True]  # a new second, a new count


def test_error_replies_are_rate_limited_and_the_rest_counted():
    clock = Clock()
    errors = ErrorLimiter(2, clock)
    assert [errors.allow() for _ in range(3)] == [True, True, False]
    clock.t += 0.5  # half a second earns one reply back
    assert [errors.allow() for _ in range(2)] == [True, False]
    clock.t += 60  # a long quiet spell holds no more than one second's worth
    assert [errors.allow() for _ in range(3)] == [True, True, False]
    assert errors.suppressed == 3


def test_the_limits_default_to_the_shared_protocol():
    limits = PROTOCOL["limits"]
    assert MessageRate().per_second == limits["max_messages_per_second"]
    assert ErrorLimiter().per_second == limits["errors_per_second"]
