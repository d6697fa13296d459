"""Data-channel messages of a live session (shared/protocol.json), validated with pydantic."""

from __future__ import annotations

import json
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, StrictBool, StrictInt, ValidationError

from srssis import conventions
from srssis.camera import Camera
from srssis.render import denoise as denoising
from srssis.render import sun as sun_modes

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
    denoise: Literal[tuple(denoising.methods())] | None = None  # shared/constants.json denoise.methods
    accumulate: StrictBool | None = None  # false: the session's history is dropped
    predict: Literal["off", "linear"] | None = None  # linear: samples where the camera will be (srssis.predict)
    jitter: StrictBool | None = None  # true: a resting view is refined in jittered sample grids, and each new view is jittered
    sun: Literal[tuple(sun_modes.modes())] | None = None  # client: the directional lights drawn by the client (srssis.render.sun)


class PingMessage(_Message):
    """Keeps a session alive while its camera rests: a client silent for silence_timeout_s is gone."""

    type: Literal["ping"]
    t: float | None = None


class ShownMessage(_Message):
    """The page applied frame `seq` (its sample is in the store and the display history)."""

    type: Literal["shown"]
    seq: StrictInt = Field(ge=0)


class BadMessage(ValueError):
    pass


MODELS = {"pose": PoseMessage, "options": OptionsMessage, "ping": PingMessage, "shown": ShownMessage}
REASON_MAX_CHARS = 200  # an error reply names what is wrong, never echoes more of the input than this


def _decode(raw: str | bytes) -> object:
    """The JSON value of a message; BadMessage for anything that is not one, whatever the decoder
    raised: invalid UTF-8 (a text message whose bytes are not UTF-8 arrives as bytes: see
    srssis.serve.rtc_compat.tolerate_bad_text), nesting deeper than Python's recursion limit
    (RecursionError), an integer of more digits than Python converts (ValueError), and the rest."""
    if isinstance(raw, (bytes, bytearray, memoryview)):
        try:
            bytes(raw).decode("utf-8")
        except UnicodeDecodeError:
            raise BadMessage("text that is not UTF-8 is not part of the protocol") from None
        raise BadMessage("binary messages are not part of the protocol")
    if not isinstance(raw, str):
        raise BadMessage(f"a message of type {type(raw).__name__} is not part of the protocol")
    if len(raw) > PROTOCOL["max_message_bytes"]:
        raise BadMessage(f"message of {len(raw)} bytes exceeds {PROTOCOL['max_message_bytes']}")
    try:
        return json.loads(raw, parse_constant=lambda c: float(c))
    except json.JSONDecodeError as exc:
        raise BadMessage(f"not JSON ({exc.msg})") from None
    except RecursionError:
        raise BadMessage("not JSON the server reads (nested too deeply)") from None
    except (ValueError, TypeError, OverflowError, MemoryError) as exc:  # e.g. a 5000-digit integer
        raise BadMessage(f"not JSON the server reads ({type(exc).__name__})") from None


def parse_up(raw: str | bytes) -> PoseMessage | OptionsMessage | PingMessage | ShownMessage:
    """A client message, or BadMessage saying in one line what is wrong with it. Nothing else is
    raised, whatever the input: every decode failure is a BadMessage (an `error` reply)."""
    data = _decode(raw)
    kind = data.get("type") if isinstance(data, dict) else None
    model = MODELS.get(kind) if isinstance(kind, str) else None
    if model is None:
        named = repr(kind) if isinstance(kind, str) or kind is None else f"of JSON type {type(kind).__name__}"
        raise BadMessage(f"unknown message type {named}"[:REASON_MAX_CHARS])
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(map(str, first["loc"])) or "message"
        raise BadMessage(f"{kind}: {where}: {first['msg']}"[:REASON_MAX_CHARS]) from None
    except (RecursionError, ValueError, TypeError) as exc:  # pydantic's own guards, should any escape it
        raise BadMessage(f"{kind}: not a valid message ({type(exc).__name__})") from None


def frame_message(seq: int, pose_seq: int, pose_t: float | None, meta: dict, size: int, kbps: float, converged: bool) -> str:
    return json.dumps({"type": "frame", "seq": seq, "pose_seq": pose_seq, "pose_t": pose_t, "meta": meta,
                       "bytes": size, "kbps": round(kbps, 1), "converged": converged})


def error_message(message: str, code: str | None = None) -> str:
    """An error in words; `code` where the page acts on it (shared/protocol.json down.error.code)."""
    return json.dumps({"type": "error", "message": message, **({"code": code} if code else {})})


def hello_message(session: str, codec: str, bitrate: int, mode: str, denoise: str, accumulate: bool,
                  predict: str = "off", sun: str = "sample") -> str:
    """The session's settings as it opens (denoise, accumulate, predict, sun: what the options message changes)."""
    return json.dumps({"type": "hello", "session": session, "codec": codec, "bitrate": bitrate, "mode": mode,
                       "denoise": denoise, "accumulate": accumulate, "predict": predict, "sun": sun})
