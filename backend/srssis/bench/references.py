"""Converged full-resolution references, and the noise ceiling they put on any PSNR measured
against them.

A reference is `Sampler.render_progressive` (passes of PASS_SPP paths, the same passes as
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
import os
import re
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable
from urllib.parse import unquote

import numpy as np

from srssis import SrssisError
from srssis.camera import Camera
from srssis.scene.gltf import Scene, load_gltf
from srssis.bench.metrics import display_float, mse, psnr_from_mse
from srssis.render.sampler import DEFAULT_MAX_DEPTH, PASS_SPP, Progress, Sample, Sampler, check_resolution, pass_plan
from srssis.scene import registry
from srssis.render.variant import select_variant
from srssis import paths

log = logging.getLogger(__name__)

REFERENCE_SEED = 0x52454631  # "REF1"
CEILING_SEEDS = (REFERENCE_SEED, REFERENCE_SEED + 1)
CHECKPOINT_S = 60.0
FORMAT = 1  # bump when what a cached file means changes
_STATE_ARRAYS = ("radiance", "emission", "albedo", "depth", "normal", "position")


def cache_dir() -> Path:
    path = paths.cache_root() / "references"
    path.mkdir(parents=True, exist_ok=True)
    return path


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


@dataclass(frozen=True)
class ReferenceKey:
    scene_hash: str
    camera: Camera  # with the render's aspect (width / height), as the sampler renders it
    width: int
    height: int
    seed: int
    max_depth: int

    @property
    def series(self) -> str:
        ident = {"format": FORMAT, "pass_spp": PASS_SPP, "scene": self.scene_hash, "camera": self.camera.model_dump(),
                 "width": self.width, "height": self.height, "seed": self.seed, "max_depth": self.max_depth}
        return hashlib.sha256(json.dumps(ident, sort_keys=True).encode()).hexdigest()[:24]

    def stem(self, spp: int) -> Path:
        return cache_dir() / f"{self.series}-{spp}spp"


def _scene_path(scene: str | Path | Scene) -> Path:
    return scene.path if isinstance(scene, Scene) else registry.resolve(str(scene))


def _label(scene: str | Path | Scene) -> str:
    """A built-in scene's name (also for its loaded Scene), else the file's name."""
    if not isinstance(scene, Scene):
        return str(scene)
    name = re.fullmatch(r"(.+)-[0-9a-f]{12}\.glb", scene.path.name)
    return name.group(1) if name and name.group(1) in registry.BUILTIN and scene.path.parent == registry.cache_dir() else scene.path.name


def _camera(camera: Camera | str, scene: str | Path | Scene, width: int, height: int) -> Camera:
    if isinstance(camera, str):  # a named pose of the scene
        poses = (scene if isinstance(scene, Scene) else load_gltf(_scene_path(scene))).poses
        if camera not in poses:
            raise SrssisError(f"scene has no pose {camera!r} (has: {', '.join(poses) or 'none'})")
        camera = poses[camera]
    return camera.with_aspect(width / height)


def _atomic_write(path: Path, write: Callable[[object], None]) -> None:
    with tempfile.NamedTemporaryFile(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp", delete=False) as tmp:
        try:
            write(tmp)
            tmp.flush()
            os.fsync(tmp.fileno())
        except BaseException:
            tmp.close()
            os.unlink(tmp.name)
            raise
    os.chmod(tmp.name, 0o644)
    os.replace(tmp.name, path)


def _state_path(stem: Path) -> Path:
    return stem.with_name(stem.name + ".state.npz")


def _save_state(stem: Path, sample: Sample) -> Path:
    scalars = {"camera": json.dumps(sample.camera.model_dump()), "width": sample.width, "height": sample.height,
               "spp": sample.spp, "seed": sample.seed, "passes": sample.passes, "render_ms": sample.render_ms,
               "variant": sample.variant, "max_depth": sample.max_depth}
    path = _state_path(stem)
    _atomic_write(path, lambda f: np.savez(f, meta=np.array(json.dumps(scalars)),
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


def _start_state(key: ReferenceKey, spp: int) -> tuple[Sample, Path] | tuple[None, None]:
    """The longest cached render of this series that a spp render can continue from."""
    pattern = re.compile(re.escape(key.series) + r"-(\d+)spp\.state\.npz$")
    plan, variant = pass_plan(spp), select_variant()
    candidates = sorted(((int(m.group(1)), p) for p in cache_dir().glob(key.series + "-*spp.state.npz")
                         if (m := pattern.match(p.name))), reverse=True)
    for n, path in candidates:
        if n > spp or (n % PASS_SPP and n != spp):
            continue
        sample = _load_state(path)
        if sample is not None and sample.variant == variant and sample.spp == n and sample.spp == sum(plan[: sample.passes]):
            return sample, path
    return None, None


def _drop_checkpoint(state: Path) -> None:
    """Removes a checkpoint's state, unless it has become a finished entry (its .npy exists)."""
    if not state.with_name(state.name.replace(".state.npz", ".npy")).exists():
        state.unlink(missing_ok=True)


def _with_poses(scene: str | Path | Scene, camera: Camera | str) -> str | Path | Scene:
    # a named pose needs the loaded scene: load it once, and render that very Scene
    return load_gltf(_scene_path(scene)) if isinstance(camera, str) and not isinstance(scene, Scene) else scene


def reference_path(scene: str | Path | Scene, camera: Camera | str, width: int, height: int, spp: int,
                   seed: int = REFERENCE_SEED, max_depth: int = DEFAULT_MAX_DEPTH) -> Path:
    """Where this reference's radiance (.npy) is (or will be) cached; its .json sits beside it."""
    cam = _camera(camera, scene, width, height)
    return ReferenceKey(scene_hash(_scene_path(scene)), cam, width, height, seed, max_depth).stem(spp).with_suffix(".npy")


def cached_spp(scene: str | Path | Scene, camera: Camera | str, width: int, height: int,
               seed: int = REFERENCE_SEED, max_depth: int = DEFAULT_MAX_DEPTH) -> list[int]:
    """The spp counts at which this reference is cached, ascending."""
    stem = reference_path(scene, camera, width, height, 1, seed, max_depth).name.removesuffix("-1spp.npy")
    found = (re.fullmatch(re.escape(stem) + r"-(\d+)spp\.npy", p.name) for p in cache_dir().glob(stem + "-*spp.npy"))
    return sorted(int(m.group(1)) for m in found if m)


def reference_info(scene: str | Path | Scene, camera: Camera | str, width: int, height: int, spp: int,
                   seed: int = REFERENCE_SEED, max_depth: int = DEFAULT_MAX_DEPTH) -> dict | None:
    """The cached reference's metadata (render_s, variant, …), or None when it is not cached."""
    path = reference_path(scene, camera, width, height, spp, seed, max_depth).with_suffix(".json")
    return json.loads(path.read_text()) if path.is_file() else None


def reference_radiance(scene: str | Path | Scene, camera: Camera | str, width: int, height: int, spp: int,
                       seed: int = REFERENCE_SEED, max_depth: int = DEFAULT_MAX_DEPTH, progress: Progress | None = None,
                       sampler: Sampler | Callable[[], Sampler] | None = None,
                       checkpoint_s: float = CHECKPOINT_S) -> np.ndarray:
    """A converged reference: linear radiance (H, W, 3) float32, row 0 at the top, from the cache or
    rendered (and cached) now, in passes of PASS_SPP. `scene` is a built-in name, a .glb/.gltf path
    or a loaded Scene; `camera` a Camera or the name of one of the scene's poses. `progress(done,
    total)` hears of every pass; raising from it stops the render, keeping what is done for the next
    call. `sampler` (or a function making one) reuses a loaded scene."""
    check_resolution(width, height, spp)
    label = _label(scene)
    scene = _with_poses(scene, camera)
    path = _scene_path(scene)
    cam = _camera(camera, scene, width, height)
    key = ReferenceKey(scene_hash(path), cam, width, height, seed, max_depth)
    stem = key.stem(spp)
    npy = stem.with_suffix(".npy")
    if npy.is_file():
        try:
            radiance = np.load(npy, allow_pickle=False)
            if radiance.shape == (height, width, 3):
                if progress is not None:
                    progress(spp, spp)
                return radiance
        except (OSError, ValueError) as exc:
            log.warning("re-rendering unreadable reference %s (%s)", npy.name, exc)

    start, start_path = _start_state(key, spp)
    if start is not None and start.spp == spp:  # a finished render that stopped before its .npy was written
        return _finish(stem, start, label, path)
    if sampler is None:
        sampler = Sampler(scene if isinstance(scene, Scene) else path)
    elif not isinstance(sampler, Sampler):
        sampler = sampler()
    if scene_hash(sampler.scene.path) != key.scene_hash:
        raise ValueError(f"the sampler given renders {sampler.scene.path.name}, not {path.name}")
    log.info("reference %s: %dx%d, %d spp%s", npy.name, width, height, spp,
             f" (continuing from {start.spp} spp)" if start is not None else "")

    own: set[Path] = {start_path} if start_path is not None else set()  # checkpoints superseded by this call's result
    state = {"sample": start, "saved_spp": start.spp if start is not None else 0, "saved_at": time.monotonic()}

    def checkpoint() -> None:
        sample = state["sample"]
        if sample is None or sample.spp == state["saved_spp"]:
            return
        saved = _save_state(key.stem(sample.spp), sample)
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
        sample = sampler.render_progressive(cam, width, height, spp, seed, max_depth=max_depth, progress=progress,
                                            start=start, on_pass=on_pass)
    except BaseException:
        checkpoint()
        raise
    radiance = _finish(stem, sample, label, path)
    for old in own:
        _drop_checkpoint(old)
    return radiance


def _finish(stem: Path, sample: Sample, label: str, path: Path) -> np.ndarray:
    _save_state(stem, sample)
    radiance = np.ascontiguousarray(sample.radiance, np.float32)
    _atomic_write(stem.with_suffix(".npy"), lambda f: np.save(f, radiance))
    info = {"scene": label, "scene_file": str(path),
            "camera": sample.camera.model_dump(), "width": sample.width, "height": sample.height, "spp": sample.spp,
            "seed": sample.seed, "max_depth": sample.max_depth, "passes": sample.passes, "variant": sample.variant,
            "render_s": round(sample.render_ms / 1000, 3)}
    _atomic_write(stem.with_suffix(".json"), lambda f: f.write(json.dumps(info, indent=2).encode()))
    return radiance


def noise_ceiling(scene: str | Path | Scene, camera: Camera | str, width: int, height: int, spp: int,
                  max_depth: int = DEFAULT_MAX_DEPTH, progress: Progress | None = None,
                  seeds: tuple[int, int] = CEILING_SEEDS, sampler: Sampler | None = None) -> dict:
    """How far two independently seeded spp references agree, on the display-referred 8-bit sRGB
    images (to_display / 255, in [0, 1]): the best PSNR anything can score against one of them.
    noise_variance = mse / 2 is one reference's per-pixel noise variance, what
    metrics.psnr_noise_corrected subtracts. The first seed is reference_radiance's default."""
    scene = _with_poses(scene, camera)
    loaded: list[Sampler] = [] if sampler is None else [sampler]

    def shared_sampler() -> Sampler:  # load the scene once, and only if something must be rendered
        if not loaded:
            loaded.append(Sampler(scene if isinstance(scene, Scene) else _scene_path(scene)))
        return loaded[0]

    images = []
    for i, seed in enumerate(seeds):
        report = (lambda done, total, i=i: progress(i * spp + done, 2 * spp)) if progress is not None else None
        images.append(display_float(reference_radiance(scene, camera, width, height, spp, seed=seed, max_depth=max_depth,
                                                       progress=report, sampler=shared_sampler)))
    m = mse(images[0], images[1])
    return {"psnr": psnr_from_mse(m), "mse": m, "noise_variance": m / 2, "spp": spp, "seeds": list(seeds)}


def reference_sample(scene: str | Path | Scene, camera: Camera | str, width: int, height: int, spp: int,
                     seed: int = REFERENCE_SEED, max_depth: int = DEFAULT_MAX_DEPTH, progress: Progress | None = None,
                     sampler: Sampler | Callable[[], Sampler] | None = None) -> Sample:
    """The whole converged Sample behind a reference (radiance, emission, albedo, G-buffer, and so
    its irradiance): a converged *sample frame*, cached like the reference."""
    reference_radiance(scene, camera, width, height, spp, seed, max_depth, progress, sampler)
    scene = _with_poses(scene, camera)
    key = ReferenceKey(scene_hash(_scene_path(scene)), _camera(camera, scene, width, height), width, height, seed, max_depth)
    sample = _load_state(_state_path(key.stem(spp)))
    if sample is None:
        raise SrssisError(f"reference state {key.stem(spp).name} is missing or unreadable")
    return sample
