"""The build's independent stages beside its simulations, in worker processes.

The proofs (SymPy), the generated C with its measurements (CasADi, the compilers, valgrind)
and the baselines' section depend on the resolved design and the scenarios only, not on the
runs; each is one call whose result is a plain, picklable object. :class:`StagePool` runs
them in ``jobs`` worker processes (``fork`` where there is one: a worker starts with the
parent's modules loaded and imports nothing again), while the build flies its scenarios
here; ``jobs = 0`` calls each in this process when its result is asked for, in the build's
own order. Either way every result, and so every artifact, is the same: the workers run
the same deterministic code on the same inputs (the reference artifacts are compared with a
parallel build by the tests).

``jobs`` is ``$VDVA_JOBS`` when set (0: no worker processes), else 2 on a machine with at
least two cores, else 0.

Examples
--------
>>> with StagePool(0) as pool:
...     job = pool.submit(sum, [1, 2, 3])
...     job.result()
6
>>> with StagePool(1) as pool:
...     jobs = [pool.submit(sum, [k, 1]) for k in range(4)]   # the last may run here
...     [j.result() for j in jobs]
[1, 2, 3, 4]
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import signal
import threading
from collections.abc import Callable
from typing import Any

from vdva_design.design import ConfigError

__all__ = ["JOBS_ENV", "StagePool", "build_jobs"]

#: The environment variable that sets the build's worker processes.
JOBS_ENV = "VDVA_JOBS"


def build_jobs() -> int:
    """Worker processes for the build's independent stages (module notes): ``$VDVA_JOBS``,
    else 2 with at least two cores, else 0.

    Raises
    ------
    ConfigError
        ``$VDVA_JOBS`` is not an integer in 0..64 (the CLI exits 2, nothing written).
    """
    given = os.environ.get(JOBS_ENV, "").strip()
    if given:
        if not given.isdigit() or int(given) > 64:
            raise ConfigError(JOBS_ENV, f"must be an integer in 0..64, got {given!r}")
        return int(given)
    return 2 if (os.cpu_count() or 1) >= 2 else 0


def _ignore_sigint() -> None:
    """A worker's initializer: Ctrl-C is the parent's to handle (:class:`StagePool`)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class _Deferred:
    """A call made when its result is first asked for (``jobs = 0``)."""

    def __init__(self, fn: Callable, args: tuple) -> None:
        self._fn, self._args, self._done, self._value = fn, args, False, None

    def result(self) -> Any:
        if not self._done:
            self._value, self._done = self._fn(*self._args), True
        return self._value


class _Job:
    """A call sent to the workers; asked for before a worker has taken it, it runs here.

    The build asks for its results in its own order while it works too: a job still waiting
    in the queue then costs this process the call instead of an idle wait (the same call on
    the same inputs, so the same result).
    """

    def __init__(self, future: cf.Future, fn: Callable, args: tuple) -> None:
        self._future, self._fn, self._args = future, fn, args

    def result(self) -> Any:
        if self._future.cancel():
            return self._fn(*self._args)
        return self._future.result()


class StagePool:
    """Run stage calls in ``jobs`` worker processes, or deferred in this one (``jobs = 0``).

    A context manager: on leaving it normally the workers are joined; on an exception (an
    interrupt) pending calls are cancelled and the workers are stopped and joined at once,
    before the build's staging folder is removed (the pool is the inner context), so none is
    left writing into it. The workers ignore SIGINT: Ctrl-C (sent to the whole process
    group) interrupts this process, which stops them. While the pool is open a SIGINT is
    also remembered, and :meth:`checkpoint` raises it again: a library that swallows the
    KeyboardInterrupt raised inside its own call (CasADi can lose it, or turn it into a
    ``SystemError``, which leaves the pool as the KeyboardInterrupt it was) cannot let an
    interrupted build finish or end in a traceback.
    """

    def __init__(self, jobs: int) -> None:
        self._pool, self._previous, self.interrupted = None, None, False
        if jobs > 0:
            method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
            self._pool = cf.ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context(method),
                                                initializer=_ignore_sigint)

    def submit(self, fn: Callable, *args):
        """``fn(*args)`` as a job with a ``result()`` method (a top-level function: it is
        pickled); a job no worker has taken when its result is asked for runs here."""
        if self._pool is None:
            return _Deferred(fn, args)
        return _Job(self._pool.submit(fn, *args), fn, args)

    def _on_sigint(self, signum, frame) -> None:
        self.interrupted = True
        raise KeyboardInterrupt

    def checkpoint(self) -> None:
        """Raise KeyboardInterrupt if a SIGINT came while the pool was open (class notes)."""
        if self.interrupted:
            raise KeyboardInterrupt

    def __enter__(self) -> StagePool:
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._on_sigint)
        return self

    def __exit__(self, kind, value, _tb) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
        if self._pool is not None:
            if kind is not None:
                for process in list((getattr(self._pool, "_processes", None) or {}).values()):
                    process.terminate()
            self._pool.shutdown(wait=True, cancel_futures=kind is not None)
        if kind is not None and self.interrupted and not issubclass(kind, KeyboardInterrupt):
            raise KeyboardInterrupt from value      # Ctrl-C, whatever a library made of it
