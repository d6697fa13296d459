"""Converged full-resolution references, and the noise ceiling they put on any PSNR measured
against them.

A reference is `Sampler.render_progressive` (its passes, progressive_plan: the same passes as
`srssis render`) run long, cached under `<cache>/references/` (cache root: $SRSSIS_CACHE, else
`<repo>/.cache`). An entry is keyed by a hash of the scene file's bytes, the camera state (with the
render's aspect), width, height, seed and max_depth (the "series"), plus its spp:

    <series>-<spp>spp.npy         linear radiance, float32 (H, W, 3), row 0 at the top
    <series>-<spp>spp.json        what it is: scene, camera, size, spp, seed, max_depth, variant, render_s
    <series>-<spp>spp.state.npz   the whole accumulated sample (to continue it to more spp)

Every file is written to a temporary name and renamed, so readers never see half a file. Passes
are deterministic (pass k uses seed pass_seed(seed, k)), so a render continued from a shorter one
of the same series is bit-identical to one rendered from scratch: asking for 1024 spp after 512
renders only the last 512, and a render that is interrupted (Ctrl-C, or an exception raised from
the progress callback) or killed leaves a checkpoint (`.state.npz` alone, written every
CHECKPOINT_S seconds and on interruption) that the next call continues from.

The default seeds are far from the small seeds live samples use, so a sample and its reference
never share paths (a same-resolution sample with the reference's seed would repeat its first pass).
"""

from __future__ import annotations

import hashlib
import json
import logging
import re
import time
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import Callable
from urllib.parse import unquote

import numpy as np

from srssis import SrssisError
from srssis.camera import Camera
from srssis.scene.gltf import Scene, load_gltf
from srssis.bench.metrics import display_float, mse, psnr_from_mse
from srssis.render import centred
from srssis.render.sampler import DEFAULT_MAX_DEPTH, Progress, Sample, Sampler, check_resolution, pass_spp_for, progressive_plan
from srssis.scene import registry
from srssis.render.variant import select_variant
from srssis import paths
from srssis.files import atomic_write

log = logging.getLogger(__name__)

REFERENCE_SEED = 0x52454631  # "REF1"
CEILING_SEEDS = (REFERENCE_SEED, REFERENCE_SEED + 1)
CHECKPOINT_S = 60.0
FORMAT = 1  # bump when what a cached file means changes
_STATE_ARRAYS = ("radiance", "emission", "albedo", "depth", "normal", "position")


def cache_dir() -> Path:
    return paths.cache_dir("references")


_hashes: dict[tuple, str] = {}


def scene_hash(path: Path) -> str:
    """SHA-256 of the scene file's bytes (and, for a .gltf, of the buffers and images it names)."""
    path = Path(path).resolve()
    st = path.stat()
    key = (str(path), st.st_size, st.st_mtime_ns)
    if key not in _hashes:
        digest = hashlib.sha256(path.read_bytes())
        if path.suffix.lower() == ".gltf":
            try:
                doc = json.loads(path.read_text())
            except (ValueError, UnicodeDecodeError):
                doc = {}
            for item in [*doc.get("buffers", []), *doc.get("images", [])]:
                uri = item.get("uri") if isinstance(item, dict) else None
                if uri and not uri.startswith("data:") and (path.parent / unquote(uri)).is_file():
                    digest.update(uri.encode() + b"\0" + (path.parent / unquote(uri)).read_bytes())
        _hashes[key] = digest.hexdigest()
    return _hashes[key]


def _scene_path(scene: str | Path | Scene) -> Path:
    return scene.path if isinstance(scene, Scene) else registry.resolve(str(scene))


def _label(scene: str | Path | Scene) -> str:
    """A built-in scene's name (also for its loaded Scene), else the file's name."""
    if not isinstance(scene, Scene):
        return str(scene)
    name = re.fullmatch(r"(.+)-[0-9a-f]{12}\.glb", scene.path.name)
    return name.group(1) if name and name.group(1) in registry.BUILTIN and scene.path.parent == registry.cache_dir() else scene.path.name


@dataclass(frozen=True)
class ReferenceSpec:
    """One series of references, normalised once: the scene to render (a loaded Scene, or its
    file), the camera with the render's aspect (width / height), size, seed and max_depth. Its
    cache entries differ only in spp. Build it with ReferenceSpec.of."""

    scene: Scene | Path = field(compare=False, repr=False)
    path: Path  # the scene file
    label: str  # what the entry's .json calls the scene
    camera: Camera
    width: int
    height: int
    seed: int = REFERENCE_SEED
    max_depth: int = DEFAULT_MAX_DEPTH
    texel_centre: bool = False  # a sample frame's texel-centred paths (Sampler); a reference jitters (a pixel average)
    footprint: float = 0.0  # texel-centred paths spread over this many texels around the centre (Sampler.render)
    sun: str = "sample"  # "client": a sample frame without its sun's direct light (srssis.render.sun)

    @classmethod
    def of(cls, scene: str | Path | Scene, camera: Camera | str, width: int, height: int,
           seed: int = REFERENCE_SEED, max_depth: int = DEFAULT_MAX_DEPTH, texel_centre: bool = False,
           footprint: float = 0.0, sun: str = "sample") -> "ReferenceSpec":
        """`scene`: a built-in name, a .glb/.gltf path or a loaded Scene; `camera`: a Camera or the
        name of one of the scene's poses (the scene is then loaded, once, and that Scene rendered)."""
        label = _label(scene)
        if isinstance(camera, str):
            scene = scene if isinstance(scene, Scene) else load_gltf(_scene_path(scene))
            camera = scene.pose(camera)
        path = _scene_path(scene)
        return cls(scene if isinstance(scene, Scene) else path, path, label, camera.with_aspect(width / height),
                   width, height, seed, max_depth, bool(texel_centre), float(footprint), sun)

    def with_seed(self, seed: int) -> "ReferenceSpec":
        return replace(self, seed=seed)

    @cached_property
    def scene_hash(self) -> str:
        return scene_hash(self.path)

    @cached_property
    def series(self) -> str:
        """What the images depend on, hashed: the scene file's bytes, camera, size, seed, max_depth."""
        ident = {"format": FORMAT, "pass_spp": pass_spp_for(self.width, self.height), "scene": self.scene_hash, "camera": self.camera.model_dump(),
                 "width": self.width, "height": self.height, "seed": self.seed, "max_depth": self.max_depth}
        if self.texel_centre:  # named only when on: the jittered entries cached before it keep their names
            ident["texel_centre"] = centred.VERSION
        if self.footprint:  # named only when on, as texel_centre
            ident["footprint"] = self.footprint
        if self.sun != "sample":  # named only when not the paper's, as texel_centre
            ident["sun"] = self.sun
        return hashlib.sha256(json.dumps(ident, sort_keys=True).encode()).hexdigest()[:24]

    def stem(self, spp: int) -> Path:
        return cache_dir() / f"{self.series}-{spp}spp"

    def path_of(self, spp: int) -> Path:
        """Where the spp reference's radiance (.npy) is (or will be) cached; its .json sits beside it."""
        return self.stem(spp).with_suffix(".npy")

    def cached_spp(self) -> list[int]:
        """The spp counts at which this reference is cached, ascending."""
        found = (re.fullmatch(re.escape(self.series) + r"-(\d+)spp\.npy", p.name) for p in cache_dir().glob(self.series + "-*spp.npy"))
        return sorted(int(m.group(1)) for m in found if m)

    def info(self, spp: int) -> dict | None:
        """The cached reference's metadata (render_s, variant, …), or None when it is not cached."""
        path = self.stem(spp).with_suffix(".json")
        return json.loads(path.read_text()) if path.is_file() else None

    def sampler(self) -> Sampler:
        """A sampler of this scene (it loads the scene into Mitsuba)."""
        return Sampler(self.scene, texel_centre=self.texel_centre)

    def radiance(self, spp: int, progress: Progress | None = None, sampler: Sampler | Callable[[], Sampler] | None = None,
                 checkpoint_s: float = CHECKPOINT_S) -> np.ndarray:
        """See reference_radiance."""
        return _radiance(self, spp, progress, sampler, checkpoint_s)

    def noise_ceiling(self, spp: int, progress: Progress | None = None, seeds: tuple[int, int] = CEILING_SEEDS,
                      sampler: Sampler | None = None) -> dict:
        """See noise_ceiling (this spec's seed is not used: each of `seeds` is)."""
        loaded: list[Sampler] = [] if sampler is None else [sampler]

        def shared_sampler() -> Sampler:  # load the scene once, and only if something must be rendered
            if not loaded:
                loaded.append(self.sampler())
            return loaded[0]

        images = []
        for i, seed in enumerate(seeds):
            report = (lambda done, total, i=i: progress(i * spp + done, 2 * spp)) if progress is not None else None
            images.append(display_float(self.with_seed(seed).radiance(spp, progress=report, sampler=shared_sampler)))
        m = mse(images[0], images[1])
        return {"psnr": psnr_from_mse(m), "mse": m, "noise_variance": m / 2, "spp": spp, "seeds": list(seeds)}

    def sample(self, spp: int, progress: Progress | None = None, sampler: Sampler | Callable[[], Sampler] | None = None) -> Sample:
        """See reference_sample."""
        self.radiance(spp, progress, sampler)
        sample = _load_state(_state_path(self.stem(spp)))
        if sample is None:
            raise SrssisError(f"reference state {self.stem(spp).name} is missing or unreadable")
        return sample


def _state_path(stem: Path) -> Path:
    return stem.with_name(stem.name + ".state.npz")


def _save_state(stem: Path, sample: Sample) -> Path:
    scalars = {"camera": json.dumps(sample.camera.model_dump()), "width": sample.width, "height": sample.height,
               "spp": sample.spp, "seed": sample.seed, "passes": sample.passes, "render_ms": sample.render_ms,
               "variant": sample.variant, "max_depth": sample.max_depth, "footprint": sample.footprint, "sun": sample.sun}
    path = _state_path(stem)
    atomic_write(path, lambda f: np.savez(f, meta=np.array(json.dumps(scalars)),
                                          **{k: getattr(sample, k) for k in _STATE_ARRAYS}))
    return path


def _load_state(path: Path) -> Sample | None:
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            arrays = {k: np.array(data[k], np.float32) for k in _STATE_ARRAYS}
        return Sample(camera=Camera.model_validate_json(meta.pop("camera")), **meta, **arrays)
    except Exception as exc:  # a truncated or foreign file: render instead
        log.warning("ignoring unreadable reference state %s (%s)", path.name, exc)
        return None


def _start_state(spec: ReferenceSpec, spp: int) -> tuple[Sample, Path] | tuple[None, None]:
    """The longest cached render of this series that a spp render can continue from."""
    pattern = re.compile(re.escape(spec.series) + r"-(\d+)spp\.state\.npz$")
    plan, step, variant = progressive_plan(spec.width, spec.height, spp), pass_spp_for(spec.width, spec.height), select_variant()
    candidates = sorted(((int(m.group(1)), p) for p in cache_dir().glob(spec.series + "-*spp.state.npz")
                         if (m := pattern.match(p.name))), reverse=True)
    for n, path in candidates:
        if n > spp or (n % step and n != spp):
            continue
        sample = _load_state(path)
        if sample is not None and sample.variant == variant and sample.spp == n and sample.spp == sum(plan[: sample.passes]):
            return sample, path
    return None, None


def _drop_checkpoint(state: Path) -> None:
    """Removes a checkpoint's state, unless it has become a finished entry (its .npy exists)."""
    if not state.with_name(state.name.replace(".state.npz", ".npy")).exists():
        state.unlink(missing_ok=True)


def _radiance(spec: ReferenceSpec, spp: int, progress: Progress | None, sampler: Sampler | Callable[[], Sampler] | None,
              checkpoint_s: float) -> np.ndarray:
    check_resolution(spec.width, spec.height, spp)
    stem = spec.stem(spp)
    npy = stem.with_suffix(".npy")
    if npy.is_file():
        try:
            radiance = np.load(npy, allow_pickle=False)
            if radiance.shape == (spec.height, spec.width, 3):
                if progress is not None:
                    progress(spp, spp)
                return radiance
        except (OSError, ValueError) as exc:
            log.warning("re-rendering unreadable reference %s (%s)", npy.name, exc)

    start, start_path = _start_state(spec, spp)
    if start is not None and start.spp == spp:  # a finished render that stopped before its .npy was written
        return _finish(spec, stem, start)
    if sampler is None:
        sampler = spec.sampler()
    elif not isinstance(sampler, Sampler):
        sampler = sampler()
    sampler = sampler.texel_centred(spec.texel_centre)  # a reference is jittered whatever the sampler's default
    if scene_hash(sampler.scene.path) != spec.scene_hash:
        raise ValueError(f"the sampler given renders {sampler.scene.path.name}, not {spec.path.name}")
    log.info("reference %s: %dx%d, %d spp%s", npy.name, spec.width, spec.height, spp,
             f" (continuing from {start.spp} spp)" if start is not None else "")

    own: set[Path] = {start_path} if start_path is not None else set()  # checkpoints superseded by this call's result
    state = {"sample": start, "saved_spp": start.spp if start is not None else 0, "saved_at": time.monotonic()}

    def checkpoint() -> None:
        sample = state["sample"]
        if sample is None or sample.spp == state["saved_spp"]:
            return
        saved = _save_state(spec.stem(sample.spp), sample)
        for old in own - {saved}:
            _drop_checkpoint(old)
        own.clear()
        own.add(saved)
        state["saved_spp"], state["saved_at"] = sample.spp, time.monotonic()
        log.info("reference %s: checkpoint at %d spp", npy.name, sample.spp)

    def on_pass(sample: Sample) -> None:
        state["sample"] = sample
        if time.monotonic() - state["saved_at"] >= checkpoint_s:
            checkpoint()

    try:
        sample = sampler.render_progressive(spec.camera, spec.width, spec.height, spp, spec.seed, max_depth=spec.max_depth,
                                            progress=progress, start=start, on_pass=on_pass, footprint=spec.footprint, sun=spec.sun)
    except BaseException:
        checkpoint()
        raise
    radiance = _finish(spec, stem, sample)
    for old in own:
        _drop_checkpoint(old)
    return radiance


def _finish(spec: ReferenceSpec, stem: Path, sample: Sample) -> np.ndarray:
    _save_state(stem, sample)
    radiance = np.ascontiguousarray(sample.radiance, np.float32)
    atomic_write(stem.with_suffix(".npy"), lambda f: np.save(f, radiance))
    info = {"scene": spec.label, "scene_file": str(spec.path),
            "camera": sample.camera.model_dump(), "width": sample.width, "height": sample.height, "spp": sample.spp,
            "seed": sample.seed, "max_depth": sample.max_depth, "passes": sample.passes, "variant": sample.variant,
            "render_s": round(sample.render_ms / 1000, 3), "texel_centre": spec.texel_centre}
    atomic_write(stem.with_suffix(".json"), json.dumps(info, indent=2).encode())
    return radiance


# --- the same, from the scene, camera, size, seed and max_depth ---------------------------------
# (each builds the ReferenceSpec once; `scene` and `camera` as ReferenceSpec.of takes them)

def reference_path(scene: str | Path | Scene, camera: Camera | str, width: int, height: int, spp: int,
                   seed: int = REFERENCE_SEED, max_depth: int = DEFAULT_MAX_DEPTH) -> Path:
    """Where this reference's radiance (.npy) is (or will be) cached; its .json sits beside it."""
    return ReferenceSpec.of(scene, camera, width, height, seed, max_depth).path_of(spp)


def cached_spp(scene: str | Path | Scene, camera: Camera | str, width: int, height: int,
               seed: int = REFERENCE_SEED, max_depth: int = DEFAULT_MAX_DEPTH) -> list[int]:
    """The spp counts at which this reference is cached, ascending."""
    return ReferenceSpec.of(scene, camera, width, height, seed, max_depth).cached_spp()


def reference_info(scene: str | Path | Scene, camera: Camera | str, width: int, height: int, spp: int,
                   seed: int = REFERENCE_SEED, max_depth: int = DEFAULT_MAX_DEPTH) -> dict | None:
    """The cached reference's metadata (render_s, variant, …), or None when it is not cached."""
    return ReferenceSpec.of(scene, camera, width, height, seed, max_depth).info(spp)


def reference_radiance(scene: str | Path | Scene, camera: Camera | str, width: int, height: int, spp: int,
                       seed: int = REFERENCE_SEED, max_depth: int = DEFAULT_MAX_DEPTH, progress: Progress | None = None,
                       sampler: Sampler | Callable[[], Sampler] | None = None,
                       checkpoint_s: float = CHECKPOINT_S) -> np.ndarray:
    """A converged reference: linear radiance (H, W, 3) float32, row 0 at the top, from the cache or
    rendered (and cached) now, in its progressive passes. `progress(done, total)` hears of every pass;
    raising from it stops the render, keeping what is done for the next call. `sampler` (or a
    function making one) reuses a loaded scene."""
    return ReferenceSpec.of(scene, camera, width, height, seed, max_depth).radiance(spp, progress, sampler, checkpoint_s)


def noise_ceiling(scene: str | Path | Scene, camera: Camera | str, width: int, height: int, spp: int,
                  max_depth: int = DEFAULT_MAX_DEPTH, progress: Progress | None = None,
                  seeds: tuple[int, int] = CEILING_SEEDS, sampler: Sampler | None = None) -> dict:
    """How far two independently seeded spp references agree, on the display-referred 8-bit sRGB
    images (to_display / 255, in [0, 1]): the best PSNR anything can score against one of them.
    noise_variance = mse / 2 is one reference's per-pixel noise variance, what
    metrics.psnr_noise_corrected subtracts. The first seed is reference_radiance's default."""
    return ReferenceSpec.of(scene, camera, width, height, seeds[0], max_depth).noise_ceiling(spp, progress, seeds, sampler)


def reference_sample(scene: str | Path | Scene, camera: Camera | str, width: int, height: int, spp: int,
                     seed: int = REFERENCE_SEED, max_depth: int = DEFAULT_MAX_DEPTH, progress: Progress | None = None,
                     sampler: Sampler | Callable[[], Sampler] | None = None, texel_centre: bool = False,
                     footprint: float = 0.0, sun: str = "sample") -> Sample:
    """The whole converged Sample behind a reference (radiance, emission, albedo, G-buffer, and so
    its irradiance): a converged *sample frame*, cached like the reference. `texel_centre`: its
    paths start at texel centres, as a live sample's do (Sampler), instead of jittered; `footprint`:
    spread over that many texels around them; `sun`: "client", without its sun (srssis.render.sun)."""
    return ReferenceSpec.of(scene, camera, width, height, seed, max_depth, texel_centre, footprint, sun).sample(spp, progress, sampler)
