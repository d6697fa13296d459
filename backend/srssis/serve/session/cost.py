"""What a live session's renders cost, for its scheduler (scheduler.py): a model learnt from its own
renders, and the memory of the last cost measured per scene that a new session starts from.

The cost per path is the median of the last renders' ms per path. The mean of the last two, as it
was, took one render the machine stalled (274 ms for 21 spp, seen) as the price of every path
after it: the session fell to 7-9 spp and, as a render's fixed part (the launch, the scene's
parameters, the denoiser: 35-50 ms at 48×36 here) weighs more per path at low spp, climbed back
slowly, for seconds, while the session beside it had 20-30. (A fixed part fitted apart, by
Theil–Sen over the same renders, was tried: with the spp of live frames it came out noisy enough
to send frames of 1 spp.)
"""

from __future__ import annotations

import statistics
from collections import OrderedDict, deque

KEPT_RENDERS = 5  # the last renders the cost is the median of
REMEMBERED_COSTS = 32  # scenes (and modes) whose last measured cost a new session starts from


class RenderCost:
    """ms per path, the median over the last KEPT_RENDERS renders (`per_path_ms`: where to start)."""

    def __init__(self, per_path_ms: float | None = None):
        self.per_path_ms = per_path_ms
        self._costs: deque[float] = deque(maxlen=KEPT_RENDERS)

    def add(self, ms: float, paths: int) -> None:
        self._costs.append(max(ms, 1e-3) / paths)  # a render timed at 0 ms (a coarse clock) is not free
        self.per_path_ms = statistics.median(self._costs)

    def ms(self, paths: float) -> float:
        return self.per_path_ms * paths

    def paths_within(self, budget_ms: float) -> float:
        return budget_ms / self.per_path_ms


class CostMemory:
    """The last cost per path measured by any session, per key (scene, mode, denoiser), for the next
    session to start from; the least recently told forgotten beyond `size`."""

    def __init__(self, size: int = REMEMBERED_COSTS):
        self.size = size
        self._costs: OrderedDict[tuple, float] = OrderedDict()

    def recall(self, key: tuple) -> float | None:
        return self._costs.get(key)

    def remember(self, key: tuple, cost_ms_per_path: float) -> None:
        self._costs[key] = cost_ms_per_path
        self._costs.move_to_end(key)
        while len(self._costs) > self.size:
            self._costs.popitem(last=False)
