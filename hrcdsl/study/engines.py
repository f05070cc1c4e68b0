"""Where a study's runs run: a local process pool, or Ray (one machine or a cluster).

Both engines take the same list of :class:`~hrcdsl.study.execute.RunTask`
and call ``on_done(index, record)`` in the caller's thread as each run
finishes, so the caller can append it to ``runs.csv`` at once. A run is a
pure function of its task (the task carries the text of the task file and
its includes, the person and the settings), so the records are the same
whichever engine, worker or node runs it.

* ``local`` — ``workers`` fresh ``spawn``-ed processes
  (:class:`concurrent.futures.ProcessPoolExecutor`), one compute thread each.
  A worker ignores Ctrl-C (the study stops it) and ends when the study
  process dies, even by SIGKILL: ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` on
  Linux, and a thread that watches the parent's pid everywhere.
* ``ray`` — Ray tasks (``num_cpus=1`` each) on a local Ray runtime started
  with ``workers`` CPUs, or on the cluster at ``address``
  (``ray.init(address=...)``); results come back through Ray's object
  store. Ray is imported only here, and only when asked for.

On any exception in the caller's thread (Ctrl-C, SIGTERM via
:func:`stop_on_signals`, a broken pool) the engine stops every run still
going — terminating the pool's processes, or cancelling the Ray tasks and
shutting down the Ray runtime it started — before the exception goes on.
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import logging
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor
from concurrent.futures import wait as _wait
from concurrent.futures.process import BrokenProcessPool
from multiprocessing import get_context
from typing import TYPE_CHECKING, Any

from hrcdsl.errors import HrcError, UsageError

if TYPE_CHECKING:
    from hrcdsl.study.execute import RunTask
    from hrcdsl.study.records import RunRecord

EXECUTORS: tuple[str, ...] = ("local", "ray")
"""The engines ``--executor`` chooses from."""

OnDone = Callable[[int, "RunRecord"], None]
"""Called with ``(task index, record)`` as each run finishes."""

THREAD_ENV: dict[str, str] = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
                              "OPENBLAS_NUM_THREADS": "1"}
"""One BLAS/torch compute thread per run, set before torch or BLAS start."""

_PR_SET_PDEATHSIG = 1
_WATCH_PERIOD = 0.5  # s between two looks at the parent's pid


class Stop(KeyboardInterrupt):
    """SIGINT or SIGTERM arrived: stop the study, keep what finished (``signum``)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


@contextlib.contextmanager
def stop_on_signals() -> Iterator[None]:
    """While inside: SIGINT and SIGTERM raise :class:`Stop` in the main thread.

    Only the first signal raises; later ones are ignored while the study
    stops its workers and writes what finished (bounded, a few seconds).
    Outside the main thread this does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    sigs = (signal.SIGINT, signal.SIGTERM)
    saved = {s: signal.getsignal(s) for s in sigs}

    def handler(signum: int, frame: object) -> None:
        for s in sigs:
            signal.signal(s, signal.SIG_IGN)
        raise Stop(signum)

    for s in sigs:
        signal.signal(s, handler)
    try:
        yield
    finally:
        for s, h in saved.items():
            signal.signal(s, h)


def die_with_parent(parent: int) -> None:
    """End this process when process ``parent`` (its parent) ends, however it ends."""
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    if os.getppid() != parent:  # it died before the line above took effect
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(_WATCH_PERIOD)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="hrcdsl-parent-watch", daemon=True).start()


def init_worker(parent: int) -> None:
    """A local worker: dies with ``parent``, ignores Ctrl-C, one compute thread, no banner.

    pybullet prints its build banner on stderr when imported; a worker imports
    it here with fd 2 briefly pointed at the null device (it keeps stderr
    for anything else) and has fd 1 on the null device (a worker has nothing to
    say on stdout: results and errors come back in the records).
    """
    die_with_parent(parent)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the study process stops its workers
    os.environ.update(THREAD_ENV)
    try:
        null = os.open(os.devnull, os.O_WRONLY)
        saved = os.dup(2)
    except OSError:  # pragma: no cover - keep the banner rather than fail
        return
    try:
        os.dup2(null, 1)
        os.dup2(null, 2)
        with contextlib.suppress(ImportError):  # the run will report it
            import pybullet  # noqa: F401
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(null)


def run(tasks: Sequence[RunTask], on_done: OnDone, *, executor: str = "local",
        workers: int = 1, address: str | None = None,
        runtime_env: Mapping[str, Any] | None = None) -> int:
    """Run ``tasks`` on ``executor``, calling ``on_done`` as each finishes; the workers used."""
    if executor == "local":
        return _run_local(tasks, on_done, workers)
    if executor == "ray":
        return _run_ray(tasks, on_done, workers, address, runtime_env)
    raise UsageError(f"--executor must be one of {', '.join(EXECUTORS)}, got {executor!r}")


def _run_local(tasks: Sequence[RunTask], on_done: OnDone, workers: int) -> int:
    from hrcdsl.study.execute import execute_run

    pool = ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"),
                               initializer=init_worker, initargs=(os.getpid(),))
    try:
        # the workers are spawned in submit(); with SIGINT blocked they inherit it blocked,
        # so a Ctrl-C at the terminal reaches only the study process
        with _sigint_blocked():
            futures: dict[Future[RunRecord], int] = {
                pool.submit(execute_run, t): i for i, t in enumerate(tasks)}
        pending = set(futures)
        while pending:
            done, pending = _wait(pending, return_when=FIRST_COMPLETED)
            for fut in sorted(done, key=futures.__getitem__):
                try:
                    rec = fut.result()
                except BrokenProcessPool:
                    raise HrcError(
                        "a study worker process died (killed from outside, out of memory, or a "
                        "crash in a native library); the runs that finished are kept — rerun "
                        "with --workers 1 to see which run kills it") from None
                on_done(futures[fut], rec)
    except BaseException:
        _stop_pool(pool)
        raise
    pool.shutdown(wait=True)
    return workers


@contextlib.contextmanager
def _sigint_blocked() -> Iterator[None]:
    if threading.current_thread() is not threading.main_thread() or not hasattr(
            signal, "pthread_sigmask"):
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _stop_pool(pool: ProcessPoolExecutor) -> None:
    """Terminate the pool's processes now (SIGTERM, then SIGKILL after 2 s) and drop the queue."""
    procs = list(getattr(pool, "_processes", {}).values())
    for p in procs:
        with contextlib.suppress(Exception):
            p.terminate()
    pool.shutdown(wait=False, cancel_futures=True)
    deadline = time.monotonic() + 2.0
    for p in procs:
        p.join(max(0.0, deadline - time.monotonic()))
    for p in procs:
        if p.is_alive():
            p.kill()
            p.join(1.0)


def ray_module() -> Any:
    """``import ray``, or a :class:`UsageError` saying how to install it."""
    try:
        import ray
    except ImportError:
        raise UsageError("--executor ray needs Ray: pip install 'hrcdsl[cluster]' "
                         "(or pip install 'ray>=2.9')") from None
    return ray


def parse_runtime_env(spec: str | None) -> dict[str, Any] | None:
    """``--runtime-env``: a JSON object, or the path of a ``.json`` file holding one."""
    if spec is None:
        return None
    text = spec
    if not spec.lstrip().startswith("{"):
        try:
            with open(spec, encoding="utf-8") as fh:
                text = fh.read()
        except OSError as exc:
            raise UsageError(f"--runtime-env: cannot read {spec}: {exc.strerror or exc}") from None
    try:
        env = json.loads(text)
    except json.JSONDecodeError as exc:
        raise UsageError(f"--runtime-env is not valid JSON: {exc}") from None
    if not isinstance(env, dict):
        raise UsageError("--runtime-env must be a JSON object, e.g. "
                         '{"pip": ["hrcdsl[cluster]"]}')
    return env


def _ray_runtime_env(extra: Mapping[str, Any] | None) -> dict[str, Any]:
    env: dict[str, Any] = dict(extra or {})
    env["env_vars"] = {**THREAD_ENV, **dict(env.get("env_vars") or {})}
    return env


def ray_run(task: RunTask) -> RunRecord:
    """A run in a Ray worker (one compute thread, as in a local worker)."""
    os.environ.update(THREAD_ENV)
    from hrcdsl.study.execute import execute_run

    return execute_run(task)


def _ray_init(ray: Any, workers: int, address: str | None,
              runtime_env: Mapping[str, Any] | None) -> None:
    kwargs: dict[str, Any] = dict(
        runtime_env=_ray_runtime_env(runtime_env), log_to_driver=False,
        logging_level=logging.ERROR, include_dashboard=False)
    try:
        if address:
            ray.init(address=address, **kwargs)
        else:
            # Ray starts its workers at nice 15 by default; a local runtime that stands in
            # for the local pool runs them at the study's own priority, as the pool does
            os.environ.setdefault("RAY_worker_niceness", "0")
            ray.init(num_cpus=workers, **kwargs)
    except (ConnectionError, ValueError, RuntimeError) as exc:
        raise UsageError(f"cannot start or join Ray{f' at {address}' if address else ''}: "
                         f"{exc}") from None


def _run_ray(tasks: Sequence[RunTask], on_done: OnDone, workers: int, address: str | None,
             runtime_env: Mapping[str, Any] | None) -> int:
    ray = ray_module()
    started = not ray.is_initialized()
    pending: list[Any] = []
    try:
        if started:
            _ray_init(ray, workers, address, runtime_env)
        slots = max(1, int(ray.cluster_resources().get("CPU", workers)))
        remote = ray.remote(num_cpus=1, max_retries=0)(ray_run)
        refs = {remote.remote(t): i for i, t in enumerate(tasks)}
        pending = list(refs)
        while pending:
            # a short timeout keeps the loop responsive to Ctrl-C and SIGTERM
            done, pending = ray.wait(pending, num_returns=1, timeout=0.25)
            for ref in sorted(done, key=refs.__getitem__):
                try:
                    rec = ray.get(ref)
                except ray.exceptions.RayError as exc:
                    raise HrcError(f"a Ray worker running a study run failed: "
                                   f"{str(exc).splitlines()[0]}") from None
                on_done(refs[ref], rec)
    except BaseException:
        with contextlib.suppress(Exception):
            for ref in pending:
                ray.cancel(ref, force=True)
        if started:
            with contextlib.suppress(Exception):
                ray.shutdown()
        raise
    if started:
        ray.shutdown()
    return slots
