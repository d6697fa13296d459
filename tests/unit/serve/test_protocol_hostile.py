"""Hostile data-channel messages: every decode failure, of whatever kind, is a BadMessage (an
`error` reply), never another exception, and the reply never echoes much of the input."""

import json

import pytest

from srssis.camera import Camera
from srssis.serve.protocol import PROTOCOL, REASON_MAX_CHARS, BadMessage, parse_up

CAM = Camera.look_at((0, 1, 3), (0, 1, 0)).model_dump()
LIMIT = PROTOCOL["max_message_bytes"]

HOSTILE = {
    "type is a list": ('{"type": []}', "JSON type list"),  # TypeError: unhashable, before
    "type is an object": ('{"type": {}}', "JSON type dict"),
    "type is a number": ('{"type": 7}', "JSON type int"),
    "30000 nested [": ("[" * 30000, "nested too deeply"),  # RecursionError, before
    "30000 nested {": ('{"a":' * 10000, "not JSON"),
    "nested camera": ('{"type": "pose", "seq": 0, "camera": ' + "[" * 900 + "]" * 900 + "}", "camera"),
    "5000-digit seq": ('{"type": "pose", "seq": ' + "9" * 5000 + ', "camera": ' + json.dumps(CAM) + "}", "not JSON"),  # ValueError, before
    "5000-digit float": ('{"type": "options", "scale": 1' + "0" * 5000 + ".5}", "scale"),
    "seq overflows a float": ('{"type": "pose", "seq": 1e400, "camera": ' + json.dumps(CAM) + "}", "seq"),
    "invalid UTF-8": (b'{"type": "ping", "t": "\xff\xfe"}', "not UTF-8"),  # UnicodeDecodeError in aiortc, before
    "lone surrogate": ('{"type": "pose", "seq": 0, "camera": {"fov": "\\ud800"}}', "camera"),
    "binary": (b"\x00\x01", "binary"),
    "NUL in text": ("\x00", "not JSON"),
    "long key echoed": (json.dumps({"type": "options", "k" * 60000: 1}), "options"),
    "long type echoed": (json.dumps({"type": "t" * 60000}), "unknown message type"),
    "too long": ("[" + "0," * 40000 + "0]", "exceeds"),
    "not a string at all": (12345, "not part of the protocol"),
    "shown seq overflows a float": ('{"type": "shown", "seq": 1e400}', "seq"),
    "shown seq is true": ('{"type": "shown", "seq": true}', "seq"),
    "shown with a payload": ('{"type": "shown", "seq": 1, "camera": ' + json.dumps(CAM) + "}", "camera"),
}


@pytest.mark.parametrize("raw,needle", HOSTILE.values(), ids=HOSTILE.keys())
def test_a_hostile_message_is_a_bad_message(raw, needle):
    with pytest.raises(BadMessage, match=needle) as caught:
        parse_up(raw)
    assert len(str(caught.value)) <= REASON_MAX_CHARS


def test_nothing_but_bad_message_escapes_whatever_the_bytes():
    """A sweep of truncations and byte flips of valid messages."""
    valid = json.dumps({"type": "pose", "seq": 3, "camera": CAM, "t": 1.5})
    for cut in range(0, len(valid), 7):
        for raw in (valid[:cut], valid[cut:], valid[:cut] + "\x7f" + valid[cut + 1:], valid.encode()[:cut] + b"\xc3"):
            try:
                parse_up(raw)
            except BadMessage:
                pass
