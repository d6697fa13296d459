"""What a live session streams. `SessionRequest` is the body of POST /api/session, with the ranges
of shared/protocol.json (`limits.session`, and the options message's own for the fields that
message changes later); `SessionOptions` is the same model plus the scene's resolved file, built
from a validated request and kept checked on every later change."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from srssis import conventions
from srssis.render import denoise as denoising
from srssis.render import sun as sun_modes
from srssis.serve.protocol import OPTION_RANGES, PROTOCOL, bounds
from srssis.serve.session.framing import FRAMERS

_LIMITS = PROTOCOL["limits"]["session"]
Mode = Literal[tuple(FRAMERS)]  # "srssis" or "pixel": full-resolution tone-mapped radiance, the paper's baseline
Denoise = Literal[tuple(denoising.methods())]
Codec = Literal[tuple(conventions.constants()["stream"]["codecs"])]


class SessionRequest(BaseModel):
    """POST /api/session: what a live session should stream."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)
    scene: str = Field(max_length=_LIMITS["scene_max_length"])
    mode: Mode = "srssis"
    codec: Codec = "h264"
    width: int = Field(**bounds(_LIMITS["width"]))  # display size
    height: int = Field(**bounds(_LIMITS["height"]))
    scale: float = Field(4.0, **bounds(OPTION_RANGES["scale"]))
    target_rate: float = Field(4.0, **bounds(OPTION_RANGES["target_rate"]))  # sample frames per second while the camera moves
    max_spp: int = Field(256, **bounds(OPTION_RANGES["max_spp"]))  # a resting view is refined up to this, then the stream goes quiet
    bitrate: int = Field(conventions.constants()["stream"]["bitrate_bps"], **bounds(_LIMITS["bitrate"]))
    denoise: Denoise = denoising.settings()["session_default"]  # what cleans each sample's irradiance (OIDN or nothing)
    accumulate: bool = True  # each sample starts from the last one's irradiance, reprojected (srssis.render.accumulate)
    predict: Literal["off", "linear"] = "linear"  # each sample where the camera will be when shown (srssis.predict)
    jitter: bool = True  # a resting view is refined in a cycle of jittered sample grids, each new view jittered (srssis.render.jitter)
    sun: Literal[tuple(sun_modes.modes())] = sun_modes.settings()["session_default"]  # client: directional lights drawn by the client


class SessionOptions(SessionRequest):
    """A session's options: the request's fields and the file its scene name resolved to. The
    options message changes scale, target_rate, max_spp, denoise, accumulate, predict, jitter and sun (scheduler.py
    CHANGEABLE_OPTIONS); each change is validated again."""

    model_config = ConfigDict(validate_assignment=True)
    scene_path: str

    @classmethod
    def from_request(cls, request: SessionRequest, scene_path) -> "SessionOptions":
        return cls(**request.model_dump(), scene_path=str(scene_path))

    @property
    def framer(self):
        return FRAMERS[self.mode]

    def sample_size(self) -> tuple[int, int]:
        return self.framer.sample_size(self.width, self.height, self.scale)
