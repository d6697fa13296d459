"""What a live session's renders cost, for its scheduler (scheduler.py): a model learnt from its own
renders, and the memory of the last cost measured per scene that a new session starts from.

The cost per path is the median of the last renders' ms per path. The mean of the last two, as it
was, took one render the machine stalled (274 ms for 21 spp, seen) as the price of every path
after it: the session fell to 7-9 spp and, as a render's fixed part (the launch, the scene's
parameters, the denoiser: 35-50 ms at 48×36 here) weighs more per path at low spp, climbed back
slowly, for seconds, while the session beside it had 20-30. (A fixed part fitted apart, by
Theil–Sen over the same renders, was tried: with the spp of live frames it came out noisy enough
to send frames of 1 spp.)

Sessions that render the same thing (scene, mode, denoiser, sample size) plan with one model, fed
by all their renders (CostMemory.model). Each with its own, a second tab that joined while the
machine was busier measured a higher cost per path, planned fewer paths, and at few paths the
fixed part made each path look dearer still: it drew 1 spp beside a first tab's 3 for seconds
(e2e/test_live.py, SwiftShader pages beside Mitsuba on 2 cores). With one model their frames have
the same spp, and a new session starts from what the others measure now.
"""

from __future__ import annotations

import statistics
from collections import OrderedDict, deque

KEPT_RENDERS = 5  # the last renders the cost is the median of
REMEMBERED_COSTS = 32  # keys (scene, mode, denoiser, sample size) whose cost model is kept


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
    """The cost model of each key (scene, mode, denoiser, sample size), shared by the sessions that
    render it; the least recently used forgotten beyond `size` (a session keeps the one it has)."""

    def __init__(self, size: int = REMEMBERED_COSTS):
        self.size = size
        self._models: OrderedDict[tuple, RenderCost] = OrderedDict()

    def model(self, key: tuple, start: float | None = None) -> RenderCost:
        """The key's model; a new one plans from `start` (ms per path) until it has measured."""
        model = self._models.setdefault(key, RenderCost(start))
        self._models.move_to_end(key)
        while len(self._models) > self.size:
            self._models.popitem(last=False)
        return model
