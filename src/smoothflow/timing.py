"""Wall time per stage of the step, for ``smoothflow bench`` and profiling."""

from __future__ import annotations

import time


class Stopwatch:
    """Accumulated wall seconds per named stage (stages may nest)::

        with clock("momentum"):
            ...

    Cheap enough (about a microsecond a stage) to stay on in every run.
    """

    def __init__(self):
        self.seconds: dict[str, float] = {}
        self._open: list[tuple[str, float]] = []
        self._next = ""

    def __call__(self, name: str) -> Stopwatch:
        self._next = name
        return self

    def __enter__(self):
        self._open.append((self._next, time.perf_counter()))
        return self

    def __exit__(self, *exc):
        name, start = self._open.pop()
        self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - start
        return False

    def reset(self) -> None:
        self.seconds.clear()
