"""What the render service is asked to do, as plain, picklable data, and the limits on it.

- `SampleJob`: one live sample frame (or, with a previous sample, the spp more paths to refine it by).
- `StillRequest`: a still sample frame (POST /api/sample), rendered in progressive passes
  (`progressive_plan`) and encoded; `scene` is the name recorded in its metadata.
- The cost of a render is its path samples, pixels × spp. `shared/constants.json` `limits.max_cost`
  caps it for every job the service takes (a request over it is refused at once, not rendered for
  days); `limits.max_render_s` caps a still's wall time (it stops at its next pass).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, StrictInt

from srssis import SrssisError, conventions
from srssis.camera import Camera
from srssis.render import denoise as denoising
from srssis.render import sun as sun_modes
from srssis.render.centred import check_footprint
from srssis.render.sampler import DEFAULT_MAX_DEPTH, MAX_DEPTH_RANGE, check_resolution, progressive_plan

DEFAULT_SPP = 16


def limits() -> dict:
    return conventions.constants()["limits"]


class ServiceBusy(SrssisError):
    """Every worker is rendering and the queue behind them is full (or the service is closing): try again shortly."""


class ClientBusy(ServiceBusy):
    """This client already has as many stills in flight as it may (HTTP 429)."""


class NoWorkers(ServiceBusy):
    """No render worker is up (all have died, or none has started yet): the job failed; rendering
    resumes when a worker returns (srssis.render.ray_workers)."""


class RenderCancelled(SrssisError):
    """The render was stopped before it finished: its client went away, or the server is shutting down."""


class RenderTimeout(SrssisError):
    """The render ran past its wall-time limit and was stopped at a pass boundary."""


def check_cost(width: int, height: int, spp: int, max_cost: int | None = None) -> None:
    """Raises SrssisError where width × height × spp path samples exceed the cost cap."""
    cap = limits()["max_cost"] if max_cost is None else max_cost
    cost = width * height * spp
    if cost > cap:
        raise SrssisError(f"{width}x{height} at {spp} spp is {cost:,} path samples, over the limit of {cap:,} "
                          f"(pixels x spp) per render; ask for fewer pixels or spp")


class SampleRequest(BaseModel):
    """The body of POST /api/sample. `scene` is a catalog name (never a path)."""

    model_config = ConfigDict(extra="forbid")

    scene: Annotated[str, Field(max_length=200)]  # a catalog name: as long as POST /api/session allows (shared/protocol.json)
    camera: Camera
    width: StrictInt
    height: StrictInt
    spp: StrictInt = DEFAULT_SPP
    seed: Annotated[StrictInt, Field(ge=0, le=2**32 - 1)] = 0
    max_depth: Annotated[StrictInt, Field(ge=MAX_DEPTH_RANGE[0], le=MAX_DEPTH_RANGE[1])] = DEFAULT_MAX_DEPTH
    denoise: Literal[tuple(denoising.methods())] = denoising.settings()["still_default"]
    sun: Literal[tuple(sun_modes.modes())] = sun_modes.settings()["still_default"]


@dataclass(frozen=True)
class SampleJob:
    """One live sample frame to render (or, with a previous sample, the spp more paths to refine
    it by). Plain data, so it can cross a process or machine boundary."""

    scene_path: str
    camera: Camera
    width: int
    height: int
    spp: int
    seed: int = 0
    max_depth: int = DEFAULT_MAX_DEPTH
    denoise: str = denoising.OFF  # what cleans the finished sample's irradiance (srssis.render.denoise)
    footprint: float = 0.0  # texels a texel's paths spread over around its centre (Sampler.render): a jittered grid's
    sun: str = sun_modes.SAMPLE  # where the directional lights' direct light is computed (srssis.render.sun)

    @property
    def cost(self) -> int:
        return self.width * self.height * self.spp

    def check(self, max_cost: int | None = None) -> None:
        """Raises SrssisError where the shared limits (resolution, spp, cost) are exceeded."""
        check_resolution(self.width, self.height, self.spp)
        denoising.check_method(self.denoise)
        check_footprint(self.footprint)
        sun_modes.check_mode(self.sun)
        check_cost(self.width, self.height, self.spp, max_cost)


@dataclass(frozen=True)
class StillRequest(SampleJob):
    """A still sample frame: the job rendered progressively and encoded, with `scene` the name
    recorded in the frame's metadata (the body's scene, resolved to scene_path)."""

    spp: int = DEFAULT_SPP
    scene: str = field(kw_only=True)

    @classmethod
    def from_body(cls, body: SampleRequest, scene_path: Path | str) -> "StillRequest":
        return cls(scene=body.scene, scene_path=str(scene_path), camera=body.camera, width=body.width,
                   height=body.height, spp=body.spp, seed=body.seed, max_depth=body.max_depth,
                   denoise=body.denoise, sun=body.sun)

    def plan(self) -> list[int]:
        """The spp of each pass (as `srssis render` renders it: the same bits)."""
        return progressive_plan(self.width, self.height, self.spp)

    def pass_job(self, spp: int, last: bool = True) -> SampleJob:
        """The job of one pass: the first renders it with this request's seed; each later one
        refines the sample so far (the sampler seeds it from the pass number). `last`: the pass
        after which the sample is denoised as the request asks (never the passes before)."""
        return SampleJob(self.scene_path, self.camera, self.width, self.height, spp, self.seed, self.max_depth,
                         self.denoise if last else denoising.OFF, sun=self.sun)


__all__ = ["ClientBusy", "DEFAULT_SPP", "NoWorkers", "RenderCancelled", "RenderTimeout", "SampleJob", "SampleRequest",
           "ServiceBusy", "StillRequest", "check_cost", "limits"]
