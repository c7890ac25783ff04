"""Ordered fan-out of independent work items: inline for one worker, Ray for more or a cluster.

Every stage that scales out (collection units, evaluation scenes) is a pure function of its
item, so results are yielded strictly in item order whatever the scheduling; a crashed worker's
item is retried (Ray replaces the worker) and the failures are counted on the result.
"""

from __future__ import annotations

import os
from collections import Counter
from collections.abc import Callable, Iterator
from typing import Any

MAX_TRIES = 3
"""Tries of an item whose worker crashed before it is reported as failed."""


class OrderedRunner:
    """Runs ``fn(*args, item, *extra(item))`` for items in order; ``results`` yields ``(item, result,
    failures)``.

    ``result`` is None when every try failed (then ``failures`` == MAX_TRIES and the last error
    is in ``self.errors[item]``). ``extra``, when given, is called as the item is handed out (so
    it may read what the results consumed so far have changed): its arguments must never change
    what ``fn`` returns for the parts the caller keeps. ``cpus``: the cores one item holds (Ray
    schedules that many per item, and a local Ray gets ``workers x cpus``).
    """

    def __init__(
        self,
        fn: Callable[..., Any],
        args: tuple,
        *,
        workers: int = 1,
        address: str | None = None,
        extra: Callable[[int], tuple] | None = None,
        cpus: int = 1,
    ):
        self.fn = fn
        self.args = args
        self.extra = extra or (lambda item: ())
        self.workers = max(1, workers)
        self.errors: dict[int, str] = {}
        self.ray = None
        self._started_ray = False
        if workers > 1 or address:
            import ray

            if not ray.is_initialized():
                if address:
                    ray.init(address=address, log_to_driver=False)
                else:
                    # Ray raises its workers' niceness 15 above the driver's, so on one machine every
                    # other job (a training beside `nice -n 10 make reference-data`) took the CPU from
                    # the workers that do all the work: a local run's workers keep the driver's.
                    os.environ.setdefault("RAY_worker_niceness", "0")
                    ray.init(num_cpus=self.workers * cpus, log_to_driver=False, include_dashboard=False)
                self._started_ray = True
            self.ray = ray
            self.remote = ray.remote(num_cpus=cpus, max_retries=0)(fn)

    def results(
        self, items: list[int], *, stop: Callable[[], bool] = lambda: False
    ) -> Iterator[tuple[int, Any, int]]:
        """Results in the order of ``items``, until ``stop()`` turns true after a yield."""
        if self.ray is None:
            yield from self._inline(items, stop)
        else:
            yield from self._ray(items, stop)

    def _inline(self, items: list[int], stop) -> Iterator[tuple[int, Any, int]]:
        from harness.errors import HarnessError

        for item in items:
            if stop():
                return
            failures = 0
            while True:
                try:
                    result = self.fn(*self.args, item, *self.extra(item))
                    break
                except HarnessError:
                    raise
                except Exception as exc:  # an unexpected crash inside an item: retried, then reported
                    failures += 1
                    self.errors[item] = repr(exc)
                    if failures >= MAX_TRIES:
                        result = None
                        break
            yield item, result, failures

    def _ray(self, items: list[int], stop) -> Iterator[tuple[int, Any, int]]:
        ray = self.ray
        pending: dict[int, Any] = {}
        done: dict[int, tuple[Any, int]] = {}
        tries: Counter = Counter()
        queue = list(items)
        order = list(items)
        cursor = 0
        while cursor < len(order):
            while queue and len(pending) + len(done) < 2 * self.workers:
                item = queue.pop(0)
                pending[item] = self.remote.remote(*self.args, item, *self.extra(item))
            ready, _ = ray.wait(list(pending.values()), num_returns=1)
            for item, ref in list(pending.items()):
                if ref not in ready:
                    continue
                del pending[item]
                try:
                    done[item] = (ray.get(ref), tries[item])
                except Exception as exc:  # a crashed worker: Ray replaces it, we retry the item
                    tries[item] += 1
                    self.errors[item] = repr(exc)
                    if tries[item] >= MAX_TRIES:
                        done[item] = (None, tries[item])
                    else:
                        pending[item] = self.remote.remote(*self.args, item, *self.extra(item))
            while cursor < len(order) and order[cursor] in done:
                item = order[cursor]
                result, failures = done.pop(item)
                cursor += 1
                yield item, result, failures
                if stop():
                    for ref in pending.values():
                        ray.cancel(ref, force=True)
                    return

    def close(self) -> None:
        """Shut Ray down if this runner started it."""
        if self._started_ray and self.ray is not None and self.ray.is_initialized():
            self.ray.shutdown()
