"""Where the (tracker, sequence) jobs of ``akkf eval / ablate / tune`` and batch ``akkf track`` run.

- ``serial``: in this process, one after the other;
- ``process``: a pool of ``workers`` spawned local processes (``concurrent.futures``), kept for the backend's life;
- ``ray``: one Ray task per job (``pip install "akkf-plugin[ray]"``). ``address=None`` starts a local Ray with
  ``workers`` CPUs; ``"auto"`` or ``"ray://host:port"`` joins an existing cluster. Jobs carry only small arguments
  (settings and data paths): workers read the data themselves, nothing large goes through the object store.

Every backend returns the results in job order and every job is deterministic, so the three give identical results.
Ctrl-C (``KeyboardInterrupt``) cancels what has not finished and shuts the workers down before re-raising.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from typing import Any

__all__ = ("BACKENDS", "Backend", "MissingExtraError", "make_backend", "require", "run_jobs")

BACKENDS = ("serial", "process", "ray")


class MissingExtraError(ImportError):
    """An optional dependency is not installed; the message names the extra that installs it."""


def require(module: str, extra: str, what: str) -> Any:
    """Import ``module`` or raise :class:`MissingExtraError` naming ``pip install "akkf-plugin[extra]"``."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingExtraError(f"{what} needs the package '{module}', which is not installed: "
                                f'pip install "akkf-plugin[{extra}]"') from None


class Backend:
    """Runs ``fn(*job)`` for every job; results in job order. Use as a context manager (or call :meth:`close`)."""

    name = "serial"

    def __init__(self, workers: int = 1) -> None:
        self.workers = max(1, int(workers))

    def map(self, fn: Callable[..., Any], jobs: Sequence[tuple], progress: bool = False, desc: str = "") -> list[Any]:
        """``[fn(*job) for job in jobs]``, with a progress bar."""
        bar = _bar(len(jobs), progress, desc)
        try:
            return self._map(fn, jobs, bar.update)
        finally:
            bar.close()

    def _map(self, fn: Callable[..., Any], jobs: Sequence[tuple], done: Callable[[], Any]) -> list[Any]:
        out = []
        for job in jobs:
            out.append(fn(*job))
            done()
        return out

    def close(self) -> None:
        """Release the workers (nothing for the serial backend)."""

    def __enter__(self) -> Backend:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def _bar(total: int, progress: bool, desc: str):
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, unit="job", disable=not progress)


class ProcessBackend(Backend):
    """A pool of spawned local processes, started on first use and kept until :meth:`close`."""

    name = "process"

    def __init__(self, workers: int = 2) -> None:
        super().__init__(workers)
        self._pool: ProcessPoolExecutor | None = None

    def _map(self, fn: Callable[..., Any], jobs: Sequence[tuple], done: Callable[[], Any]) -> list[Any]:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=get_context("spawn"))
        futures = [self._pool.submit(fn, *job) for job in jobs]
        for f in futures:
            f.add_done_callback(lambda _: done())
        try:
            return [f.result() for f in futures]
        except BaseException:  # Ctrl-C or a failed job: stop everything still queued, then re-raise
            for f in futures:
                f.cancel()
            self.close(wait=False)
            raise

    def close(self, wait: bool = True) -> None:
        """Shut the pool down (``wait=False``: do not wait for running jobs, e.g. after Ctrl-C)."""
        if self._pool is not None:
            self._pool.shutdown(wait=wait, cancel_futures=True)
            self._pool = None


class RayBackend(Backend):
    """One Ray task per job, on a local Ray (``address=None``) or an existing cluster (``"auto"``, ``ray://...``)."""

    name = "ray"

    def __init__(self, workers: int = 2, address: str | None = None) -> None:
        super().__init__(workers)
        self.ray = require("ray", "ray", "--backend ray")
        self.address = address
        self._started = False
        self._remote: dict[Callable, Any] = {}

    def _init(self) -> None:
        if self.ray.is_initialized():
            return
        kw: dict[str, Any] = {"include_dashboard": False, "configure_logging": False}  # jobs' warnings reach the user
        if self.address is None:
            kw["num_cpus"] = self.workers
        self.ray.init(address=self.address, **kw)
        self._started = True

    def _map(self, fn: Callable[..., Any], jobs: Sequence[tuple], done: Callable[[], Any]) -> list[Any]:
        self._init()
        remote = self._remote.get(fn)
        if remote is None:
            remote = self._remote[fn] = self.ray.remote(num_cpus=1, max_retries=0)(fn)
        refs = [remote.remote(*job) for job in jobs]
        index = {ref: i for i, ref in enumerate(refs)}
        out: list[Any] = [None] * len(refs)
        pending = list(refs)
        try:
            while pending:
                ready, pending = self.ray.wait(pending, num_returns=1)
                out[index[ready[0]]] = self.ray.get(ready[0])
                done()
        except BaseException:  # Ctrl-C or a failed task: cancel the rest, then re-raise
            for ref in pending:
                self.ray.cancel(ref, force=True)
            self.close()
            raise
        return out

    def close(self) -> None:
        """Shut down the Ray this backend started (a cluster it only joined is disconnected, not stopped)."""
        if self._started and self.ray.is_initialized():
            self.ray.shutdown()
        self._started = False
        self._remote.clear()


def make_backend(name: str | None = None, workers: int = 2, address: str | None = None) -> Backend:
    """The backend called ``name`` (default: ``process`` for ``workers > 1``, else ``serial``)."""
    if name is None:
        name = "process" if workers > 1 else "serial"
    if name not in BACKENDS:
        raise ValueError(f"unknown backend {name!r}; expected one of {', '.join(BACKENDS)}")
    if address is not None and name != "ray":
        raise ValueError(f"--address is for --backend ray, not {name}")
    if name == "serial":
        return Backend(1)
    if name == "process":
        return ProcessBackend(workers)
    return RayBackend(workers, address)


def run_jobs(fn: Callable[..., Any], jobs: list[tuple], workers: int, progress: bool, desc: str,
             backend: Backend | None = None) -> list[Any]:
    """``fn(*job)`` for every job, results in job order.

    On ``backend``, or (None) serially for ``workers <= 1`` and in a pool of spawned processes otherwise (started
    and shut down for this call).
    """
    if backend is not None:
        return backend.map(fn, jobs, progress, desc)
    with make_backend(None, workers) as own:
        return own.map(fn, jobs, progress, desc)
