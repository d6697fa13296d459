"""Data-channel messages: shared/protocol.json and the pydantic models agree; bad input is named."""

import json

import pytest

from srssis import conventions
from srssis.serve import protocol
from srssis.camera import Camera
from srssis.serve.protocol import BadMessage, OptionsMessage, PingMessage, PoseMessage, ShownMessage, parse_up

CAM = Camera.look_at((0, 1, 3), (0, 1, 0)).model_dump()


def test_models_cover_the_shared_messages():
    shared = protocol.PROTOCOL["up"]
    assert set(shared) == set(protocol.MODELS)
    for name, model in protocol.MODELS.items():
        fields = set(model.model_fields)
        assert set(shared[name]["properties"]) == fields, name
        assert set(shared[name]["required"]) == {n for n, f in model.model_fields.items() if f.is_required()}, name
    opt = shared["options"]["properties"]
    assert OptionsMessage.model_json_schema()["properties"]["scale"]["anyOf"][0]["maximum"] == opt["scale"]["maximum"]


def test_valid_messages_parse():
    assert parse_up(json.dumps({"type": "pose", "seq": 3, "camera": CAM, "t": 12.5})).seq == 3
    assert parse_up('{"type": "options", "scale": 2}').scale == 2
    assert isinstance(parse_up('{"type": "ping"}'), PingMessage)
    assert parse_up('{"type": "shown", "seq": 7}') == ShownMessage(type="shown", seq=7)


@pytest.mark.parametrize(
    "raw,needle",
    [
        ("not json", "not JSON"),
        ("[1, 2]", "unknown message type"),
        ('{"type": "warp"}', "unknown message type 'warp'"),
        ('{"type": "pose", "seq": -1, "camera": ' + json.dumps(CAM) + "}", "seq"),
        ('{"type": "pose", "seq": 1, "camera": ' + json.dumps({**CAM, "fov": 179.5}) + "}", "fov"),
        ('{"type": "pose", "seq": 1, "camera": ' + json.dumps(CAM).replace("60.0", "NaN") + "}", "camera"),
        ('{"type": "options", "scale": 1e9}', "scale"),
        ('{"type": "options", "extra": 1}', "extra"),
        ('{"type": "shown"}', "seq"),
        ('{"type": "shown", "seq": -3}', "seq"),
        ('{"type": "shown", "seq": "7"}', "seq"),
        ('{"type": "shown", "seq": 1.5}', "seq"),
        ("x" * 70000, "exceeds"),
        (b"\x00\x01", "binary"),
    ],
)
def test_bad_messages_say_what_is_wrong(raw, needle):
    with pytest.raises(BadMessage, match=needle):
        parse_up(raw)


def test_shared_ranges_become_pydantic_bounds():
    assert protocol.bounds({"type": "number", "exclusiveMinimum": 0, "maximum": 60}) == {"gt": 0, "le": 60}
    assert protocol.bounds({"minimum": 1, "exclusiveMaximum": 2}) == {"ge": 1, "lt": 2}
    with pytest.raises(BadMessage, match="target_rate"):
        parse_up('{"type": "options", "target_rate": 0}')  # exclusiveMinimum 0 in shared/protocol.json


def test_options_carry_denoise_and_accumulate_checked_against_the_shared_methods():
    message = parse_up('{"type": "options", "denoise": "off", "accumulate": false}')
    assert (message.denoise, message.accumulate, message.scale) == ("off", False, None)
    schema = OptionsMessage.model_json_schema()["properties"]
    assert schema["denoise"]["anyOf"][0]["enum"] == list(conventions.constants()["denoise"]["methods"])
    assert protocol.PROTOCOL["up"]["options"]["properties"]["accumulate"] == {"type": "boolean"}


@pytest.mark.parametrize("raw,needle", [
    ('{"type": "options", "denoise": "bm3d"}', "denoise"),
    ('{"type": "options", "denoise": 1}', "denoise"),
    ('{"type": "options", "accumulate": "yes"}', "accumulate"),
    ('{"type": "options", "accumulate": 1}', "accumulate"),  # a boolean, not a number
])
def test_bad_denoise_or_accumulate_is_named(raw, needle):
    with pytest.raises(BadMessage, match=f"options: {needle}"):
        parse_up(raw)


def test_the_hello_names_the_sessions_denoise_and_accumulate():
    hello = json.loads(protocol.hello_message("s1", "h264", 1_500_000, "srssis", "oidn", True))
    assert set(hello) <= set(protocol.PROTOCOL["down"]["hello"]["properties"])
    assert (hello["denoise"], hello["accumulate"]) == ("oidn", True)
