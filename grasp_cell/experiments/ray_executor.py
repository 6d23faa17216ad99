"""The Ray executor (``--executor ray``): one Ray task per unit of an experiment.

Imported only when Ray is asked for (:func:`grasp_cell.experiments.executors.make_executor`), so
Ray stays an optional extra. The tasks are submitted longest first
(:func:`~grasp_cell.experiments.units.longest_first`); each runs one unit
(:func:`~grasp_cell.experiments.units.run_unit`) and returns its rows and the policy's final
state; a Ray worker process keeps the world it built (one compiled cell per object, bounded by
``CellWorld(max_cells=...)``) for the next units of the same run. A task whose worker dies is
retried by Ray (``max_retries``); it reruns the unit from the rows the driver had when it was
submitted, so the retried result is the same. A unit's rows reach the driver when the unit ends;
the driver writes them in the plan's order (:class:`~grasp_cell.experiments.units.PlanOrder`):
``trials.csv`` then has the same bytes as a one-worker local run, whatever the number of Ray workers.

A local instance starts only with token authentication (``RAY_AUTH_MODE=token``, Ray >= 2.59's
default; a user's ``RAY_AUTH_MODE=disabled`` is refused): a client without this user's
``~/.ray/auth_token`` is refused. On a cluster (``--address``) the
cluster's own settings decide: start it with ``RAY_AUTH_MODE=token`` on every node and give the
driver the same token (README, "Ray and security"). Every node needs the same grasp_cell installed (and its OpenGL
backend); a local instance's workers inherit the driver's environment (``PYTHONPATH``,
``MUJOCO_GL``, the one-thread render settings of
:func:`grasp_cell.experiments.executors.single_threaded_workers`).
"""

from __future__ import annotations

import atexit
import contextlib
import os
import signal
import socket
import threading
import uuid
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import ray

from grasp_cell.errors import ConfigError, GraspCellError
from grasp_cell.experiments.units import UnitJob, WorldFactory, longest_first, process_world, run_unit

__all__ = ["MIN_RAY", "RayExecutor", "check_local_auth", "check_ray_version", "probe_head"]

#: seconds to wait for a TCP answer from a cluster's head before saying nothing is there
PROBE_TIMEOUT_S = 5.0
#: the first Ray whose instances take token authentication (``RAY_AUTH_MODE=token``); before it a
#: local instance let any client that reached its ports (every interface) run code
MIN_RAY = (2, 59)
#: Ray's switch of token authentication, and the value a local instance needs
AUTH_MODE_VAR, AUTH_MODE = "RAY_AUTH_MODE", "token"


def check_ray_version(version: str | None = None) -> None:
    """Refuse a Ray older than :data:`MIN_RAY` (one line: what to install)."""
    version = ray.__version__ if version is None else version
    parts = []
    for word in version.split(".")[:2]:
        digits = "".join(c for c in word if c.isdigit())
        parts.append(int(digits) if digits else 0)
    if tuple(parts) < MIN_RAY:
        need = ".".join(map(str, MIN_RAY))
        raise ConfigError(f"--executor ray: Ray {version} has no token authentication (a local instance runs any "
                          f"client's code); pip install -U 'ray>={need}'")


def check_local_auth() -> None:
    """Refuse to start a local instance without token authentication: its GCS and raylets listen
    on every interface (Ray resolves 127.0.0.1 to the machine's address), and only the token Ray
    keeps in this user's ``~/.ray/auth_token`` stops another client from running code there. Ray
    reads ``RAY_AUTH_MODE`` once per process, when it is imported, so it cannot be switched on
    here: the user's environment must not turn it off."""
    # Ray >= 2.59; its stubs lack these
    from ray._raylet import AuthenticationMode, get_authentication_mode  # type: ignore[attr-defined]  # noqa: PLC0415

    if get_authentication_mode() != AuthenticationMode.TOKEN:
        raise ConfigError(f"--executor ray: {AUTH_MODE_VAR}={os.environ.get(AUTH_MODE_VAR, '')!r} turns off the "
                          f"local Ray instance's token authentication (any client reaching its ports could run "
                          f"code); unset it or set {AUTH_MODE_VAR}={AUTH_MODE}")


def _head_address(address: str) -> str | None:
    """The ``host:port`` that joining ``address`` would contact, where it can be known without Ray:
    ``host:port`` itself (``ray://`` stripped), or for ``auto`` ``$RAY_ADDRESS`` or the address
    the last ``ray start`` on this machine recorded; None when Ray must look for itself."""
    if address == "auto":
        address = os.environ.get("RAY_ADDRESS", "")
        if not address or address == "auto":
            recorded = Path(os.environ.get("RAY_TMPDIR", "/tmp")) / "ray" / "ray_current_cluster"
            try:
                address = recorded.read_text(encoding="utf-8").strip()
            except OSError:
                return None
    address = address.removeprefix("ray://")
    return address or None


def probe_head(address: str, timeout: float = PROBE_TIMEOUT_S) -> None:
    """Fail in seconds, with one line, when nothing answers at ``address``'s head: Ray itself
    retries the GCS for minutes (and may not see Ctrl-C meanwhile)."""
    target = _head_address(address)
    if target is None:
        return
    host, sep, port = target.rpartition(":")
    if not sep or not port.isdigit() or not host:
        raise ConfigError(f"--address {address}: not 'auto' or HOST:PORT")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout).close()
    except OSError as exc:
        why = "connection refused" if isinstance(exc, ConnectionRefusedError) else (
            f"no answer in {timeout:g} s" if isinstance(exc, TimeoutError) else (exc.strerror or type(exc).__name__))
        seen = "" if target == address else f" (the head {target})"
        raise ConfigError(f"--address {address}: no Ray cluster there{seen}: {why}") from None


@contextlib.contextmanager
def _signals_kill() -> Iterator[None]:
    """Ctrl-C and SIGTERM end the process while Ray connects: ``ray.init`` can block in C++ for
    minutes retrying a GCS, where Python's handlers never run. Nothing is written before it
    returns (the run's folder comes after). Handlers Ray installs meanwhile are kept."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    saved = {sig: signal.signal(sig, signal.SIG_DFL) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in saved.items():
            if signal.getsignal(sig) == signal.SIG_DFL:
                signal.signal(sig, handler)



@ray.remote(num_cpus=1)
def _run_unit_task(token: str, factory: WorldFactory, job: UnitJob) -> tuple[list[dict[str, Any]], Any]:
    rows: list[dict[str, Any]] = []
    state = run_unit(job, process_world(token, factory), rows.append)
    return rows, state


@ray.remote(num_cpus=1)
def _map_task(fn: Callable[[Any], list[dict[str, Any]]], item: Any,
              cleanup: Callable[[], None] | None) -> list[dict[str, Any]]:
    if cleanup is not None and not _CLEANUPS.get(cleanup):
        _CLEANUPS[cleanup] = True
        atexit.register(cleanup)  # the worker's resources (renderers) go when it exits
    return fn(item)


#: the cleanups this worker process registered (one registration each)
_CLEANUPS: dict[Any, bool] = {}


def _result(ref: Any) -> Any:
    """A task's result; a user error raised in the task is raised again as itself (one line),
    not as Ray's wrapper with the worker's traceback."""
    try:
        return ray.get(ref)
    except ray.exceptions.RayTaskError as exc:
        if isinstance(exc.cause, GraspCellError):
            raise exc.cause from None
        raise


class RayExecutor:
    """Units as Ray tasks, on a private local Ray instance of ``workers`` CPUs (``address`` None:
    started for this run even when another Ray instance runs on the machine) or on the cluster at
    ``address`` (``auto`` or ``host:port``). An instance the caller already
    connected (``ray.is_initialized()``) is used as it is and left running; ``with executor:``
    keeps one connection over several runs."""

    def __init__(self, workers: int = 1, address: str | None = None, max_retries: int = 3) -> None:
        self.workers, self.address, self.max_retries = workers, address, max_retries
        self._started = False
        self.cpus: float | None = None  # the instance's CPUs, read when connected

    def __enter__(self) -> RayExecutor:
        """Connect once for several runs (a sweep's grid points); :meth:`__exit__` disconnects."""
        self._started = self._connect()
        return self

    def __exit__(self, *exc: object) -> None:
        if getattr(self, "_started", False):
            ray.shutdown()
            self._started = False

    def _connect(self) -> bool:
        """Start or join Ray unless connected already; True when this call connected."""
        if ray.is_initialized():
            return False
        check_ray_version()
        if self.address:
            probe_head(self.address)
        else:
            check_local_auth()
        try:
            # No --address: a private local instance ("local"), never the cluster that
            # RAY_ADDRESS or the last `ray start` on this machine points at (Ray's default).
            # A cluster's authentication is its own (``ray start`` with RAY_AUTH_MODE=token).
            with _signals_kill():
                ray.init(address=self.address or "local", num_cpus=None if self.address else self.workers,
                         include_dashboard=False, log_to_driver=False)
        except (ConnectionError, TimeoutError) as exc:  # an address with no cluster behind it
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise ConfigError(f"--address {self.address}: cannot join a Ray cluster ({first})") from None
        self.cpus = float(ray.cluster_resources().get("CPU", 0.0))
        return True

    def describe(self) -> str:
        """``Ray: N CPU(s)`` (the instance's CPUs as last seen, else the ``workers`` asked for)."""
        if self.cpus is None and ray.is_initialized():
            self.cpus = float(ray.cluster_resources().get("CPU", 0.0))
        cpus = self.workers if self.cpus is None else self.cpus
        where = f" at {self.address}" if self.address else ", a local instance"
        return f"Ray{where}: {cpus:g} CPU(s)"

    def run(self, jobs: list[UnitJob], factory: WorldFactory, take: Callable[[dict[str, Any]], None],
            expected: Callable[[], bool]) -> dict[tuple[int, str, int], Any]:
        """Run ``jobs`` as tasks; each unit's rows go to ``take`` when it ends (module doc)."""
        started = self._connect()
        pending: dict[Any, tuple[int, str, int]] = {}
        try:
            factory_ref = ray.put(factory)
            token = uuid.uuid4().hex
            task = _run_unit_task.options(max_retries=self.max_retries)
            # submitted longest first (Ray starts tasks in about that order)
            pending = {task.remote(token, factory_ref, job): job.unit.key for job in longest_first(jobs)}
            return self._collect(pending, take)
        finally:
            for ref in pending:  # on an error or Ctrl-C: resume redoes the units not written
                ray.cancel(ref, force=True)
            if started:
                ray.shutdown()

    def map(self, fn: Callable[[Any], list[dict[str, Any]]], items: Sequence[Any],
            take: Callable[[dict[str, Any]], None], cleanup: Callable[[], None] | None = None) -> None:
        """``fn`` over ``items`` as Ray tasks (retried when a worker dies); rows to ``take`` as
        tasks finish."""
        started = self._connect()
        pending: list[Any] = []
        try:
            fn_ref, cleanup_ref = ray.put(fn), ray.put(cleanup)
            task = _map_task.options(max_retries=self.max_retries)
            pending = [task.remote(fn_ref, item, cleanup_ref) for item in items]
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                for row in _result(ready[0]):
                    take(row)
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)
            if started:
                ray.shutdown()

    @staticmethod
    def _collect(pending: dict[Any, tuple[int, str, int]],
                 take: Callable[[dict[str, Any]], None]) -> dict[tuple[int, str, int], Any]:
        """Wait for the tasks; each finished unit's rows to ``take``, its state returned."""
        states: dict[tuple[int, str, int], Any] = {}
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                key = pending.pop(ref)
                rows, state = _result(ref)
                for row in rows:
                    take(row)
                states[key] = state
        return states
