"""Data-channel messages of a live session (shared/protocol.json), validated with pydantic."""

from __future__ import annotations

import json
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from srssis import conventions
from srssis.camera import Camera

PROTOCOL = conventions.load("protocol.json")
OPTION_RANGES = PROTOCOL["up"]["options"]["properties"]
_BOUNDS = {"minimum": "ge", "maximum": "le", "exclusiveMinimum": "gt", "exclusiveMaximum": "lt"}


def bounds(spec: dict) -> dict:
    """A JSON Schema range ({"minimum": 1, "maximum": 16}) as pydantic Field arguments (ge=1, le=16)."""
    return {_BOUNDS[k]: v for k, v in spec.items() if k in _BOUNDS}


class _Message(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class PoseMessage(_Message):
    type: Literal["pose"]
    seq: int = Field(ge=0)
    camera: Camera
    t: float | None = None


class OptionsMessage(_Message):
    type: Literal["options"]
    scale: float | None = Field(None, **bounds(OPTION_RANGES["scale"]))
    target_rate: float | None = Field(None, **bounds(OPTION_RANGES["target_rate"]))
    max_spp: int | None = Field(None, **bounds(OPTION_RANGES["max_spp"]))


class PingMessage(_Message):
    """Keeps a session alive while its camera rests: a client silent for silence_timeout_s is gone."""

    type: Literal["ping"]
    t: float | None = None


class BadMessage(ValueError):
    pass


def parse_up(raw: str | bytes) -> PoseMessage | OptionsMessage | PingMessage:
    """A client message, or BadMessage saying in one line what is wrong with it."""
    if isinstance(raw, bytes):
        raise BadMessage("binary messages are not part of the protocol")
    if len(raw) > PROTOCOL["max_message_bytes"]:
        raise BadMessage(f"message of {len(raw)} bytes exceeds {PROTOCOL['max_message_bytes']}")
    try:
        data = json.loads(raw, parse_constant=lambda c: float(c))
    except json.JSONDecodeError as exc:
        raise BadMessage(f"not JSON ({exc.msg})") from None
    kind = data.get("type") if isinstance(data, dict) else None
    model = {"pose": PoseMessage, "options": OptionsMessage, "ping": PingMessage}.get(kind)
    if model is None:
        raise BadMessage(f"unknown message type {kind!r}")
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        first = exc.errors()[0]
        raise BadMessage(f"{kind}: {'.'.join(map(str, first['loc'])) or 'message'}: {first['msg']}") from None


def frame_message(seq: int, pose_seq: int, pose_t: float | None, meta: dict, size: int, kbps: float, converged: bool) -> str:
    return json.dumps({"type": "frame", "seq": seq, "pose_seq": pose_seq, "pose_t": pose_t, "meta": meta,
                       "bytes": size, "kbps": round(kbps, 1), "converged": converged})


def error_message(message: str) -> str:
    return json.dumps({"type": "error", "message": message})


def hello_message(session: str, codec: str, bitrate: int, mode: str) -> str:
    return json.dumps({"type": "hello", "session": session, "codec": codec, "bitrate": bitrate, "mode": mode})
