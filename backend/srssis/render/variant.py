"""Chooses the fastest Mitsuba variant that works here, once per process.

Order: cuda_ad_rgb (a working GPU), llvm_ad_rgb (LLVM >= 19: older LLVMs abort the process on the
first render, uncatchably), scalar_rgb. SRSSIS_VARIANT forces one.
"""

from __future__ import annotations

import logging
import os
from functools import cache
from pathlib import Path
from srssis import paths

log = logging.getLogger(__name__)

LLVM_CANDIDATES = ("/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1", "/usr/lib/aarch64-linux-gnu/libLLVM.so.19.1")
MIN_LLVM = (19,)


def _prepare_environment() -> None:
    # Dr.Jit reads these when it is first imported.
    if "DRJIT_LIBLLVM_PATH" not in os.environ:
        for candidate in LLVM_CANDIDATES:
            if Path(candidate).exists():
                os.environ["DRJIT_LIBLLVM_PATH"] = candidate
                break
    cache_dir = paths.cache_root() / "drjit"
    try:
        cache_dir.mkdir(parents=True, exist_ok=True)
        os.environ.setdefault("DRJIT_CACHE_DIR", str(cache_dir))
    except OSError:
        pass


def _try_cuda(mi) -> bool:
    if "cuda_ad_rgb" not in mi.variants():
        return False
    try:
        mi.set_variant("cuda_ad_rgb")
        import drjit as dr

        dr.eval(dr.cuda.Float(1.0) + 1.0)
        return True
    except Exception:
        return False


def _try_llvm(mi) -> tuple[bool, str]:
    try:
        mi.set_variant("llvm_ad_rgb")
        import drjit as dr

        version = tuple(dr.detail.llvm_version())
    except Exception as exc:
        return False, f"LLVM backend unavailable ({exc})"
    if version < MIN_LLVM:
        return False, f"LLVM {'.'.join(map(str, version))} < 19 (install libllvm19)"
    return True, ""


@cache
def select_variant() -> str:
    _prepare_environment()
    import mitsuba as mi

    mi.set_log_level(mi.LogLevel.Warn)
    forced = os.environ.get("SRSSIS_VARIANT")
    if forced:
        mi.set_variant(forced)
        log.info("Mitsuba variant %s (forced by SRSSIS_VARIANT)", forced)
        return forced
    if _try_cuda(mi):
        chosen, why = "cuda_ad_rgb", "GPU available"
    else:
        ok, why = _try_llvm(mi)
        chosen = "llvm_ad_rgb" if ok else "scalar_rgb"
        why = why or "no GPU; LLVM >= 19 found"
        if not ok:
            mi.set_variant(chosen)
    log.info("Mitsuba variant %s (%s)", chosen, why)
    return chosen


def mitsuba():
    """The mitsuba module with the selected variant set."""
    select_variant()
    import mitsuba as mi

    return mi
