"""Jittered samples at rest (beyond the paper): while a view rests, each refinement moves the
sample's texel grid by a sub-texel offset, so that its texel centres land on another of the k × k
display pixels a texel covers at magnification k. The client's display-resolution history
(web/passes/HistoryPass.js) keeps every landing, so after k² samples each display pixel has its own
irradiance (shadow edges included), not a filtered neighbour's.

The offsets visit the k × k cells in the order the Halton (2, 3) sequence first falls in them, so
every prefix is spread over the texel (as TAA's jitter is), and the cycle covers every cell once.
"""

from __future__ import annotations

import math
from functools import lru_cache

from srssis import conventions


def halton(index: int, base: int) -> float:
    """The index-th (from 1) element of the van der Corput sequence in `base`."""
    f, r = 1.0, 0.0
    while index > 0:
        f /= base
        r += f * (index % base)
        index //= base
    return r


def cells(k: int) -> int:
    """The display pixels per texel side the jitter steps over: the magnification, rounded half up
    as the page's Math.round does (it counts the cycle's grids: HistoryPass.trackCycle), at least 1."""
    return max(1, int(math.floor(k + 0.5)))


@lru_cache(maxsize=16)
def sequence(k: int) -> tuple[tuple[float, float], ...]:
    """The k² offsets of one cycle (texels, x right, y up, each in (−0.5, 0.5)): cell (a, b)'s
    centre, ((a + 0.5) / k − 0.5, (b + 0.5) / k − 0.5), in the Halton (2, 3) order."""
    n = cells(k)
    seen: list[tuple[int, int]] = []
    i = 1
    while len(seen) < n * n:
        cell = (min(n - 1, int(halton(i, 2) * n)), min(n - 1, int(halton(i, 3) * n)))
        if cell not in seen:
            seen.append(cell)
        i += 1
    return tuple(((a + 0.5) / n - 0.5, (b + 0.5) / n - 0.5) for a, b in seen)


def footprint(k: float) -> float:
    """The texels a jittered grid's texel spreads its paths over at magnification k: the display
    pixels of constants irradiance.grid_footprint_px, in texels of k × k display pixels (1 / k at 1 px)."""
    return min(1.0, conventions.constants()["irradiance"]["grid_footprint_px"] / cells(k))


def offset(index: int, k: float) -> tuple[float, float]:
    """The jitter of a view's index-th jittered sample at magnification k (cycling every k² samples)."""
    cycle = sequence(cells(k))
    return cycle[index % len(cycle)]
