"""A background thread for work its caller needs a little later: numpy, scipy's FFTs and
LAPACK release the GIL, so on a free core it runs beside the caller (no ROS import)."""

import os
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any


class Worker:
    """One thread, made when first asked for, one task at a time in the order submitted.

    It is made again in a forked child, where the parent's thread does not run (the
    parent's executor would wait for it for ever), and takes nothing while the interpreter
    shuts down (the caller then does the work itself).
    """

    def __init__(self, name: str) -> None:
        self.name = name
        self._executor: ThreadPoolExecutor | None = None
        os.register_at_fork(after_in_child=self._forget)

    def _forget(self) -> None:
        self._executor = None

    def submit(self, task: Callable[..., Any], *args: Any) -> Future | None:
        """``task(*args)`` on the thread; None while the interpreter shuts down."""
        if self._executor is None:
            self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix=self.name)
        try:
            return self._executor.submit(task, *args)
        except RuntimeError:  # "cannot schedule new futures after interpreter shutdown"
            return None


class NoWorker:
    """A worker that takes nothing, as a :class:`Worker` does while the interpreter shuts
    down: each caller does its task itself (the one-thread baseline of the benchmarks)."""

    def submit(self, task: Callable[..., Any], *args: Any) -> None:
        """Nothing: the caller does ``task(*args)`` itself when it needs it."""
        return None
