"""Worker processes of ``table1`` and ``sweep``: how they start, die with their parent, and
what SIGINT and SIGTERM do -- the one mechanism of the parallel engine, :mod:`auvpf.parallel`.

In the command's process (the parent):

* :func:`signal_handlers` installs :func:`on_signal` for SIGINT and SIGTERM. The first signal
  is recorded and raised in the main thread (:class:`KeyboardInterrupt`, :class:`Terminated`);
  later ones are recorded only, so that the clean-up runs undisturbed. A handler's exception
  is lost when it lands inside a finalizer or an at-fork callback (Python prints "Exception
  ignored" and goes on), so the loops that wait for workers call :func:`raise_if_signalled`:
  a signal is never swallowed. That "Exception ignored" report of the handler's own
  exception (a traceback of some library's finalizer or gc callback, Dask's among them) is
  dropped by :func:`_quiet_unraisable`, so the interruption stays one ``error:`` line.
* :func:`signals_blocked` blocks both signals in the calling thread while a pool forks its
  workers: no handler runs inside the fork machinery, and a signal that arrives meanwhile is
  delivered as soon as the workers exist. Threads started meanwhile (the executor's manager)
  keep them blocked, so signals always reach the main thread.
* :func:`stop_pool` ends a :class:`concurrent.futures.ProcessPoolExecutor`; after an
  interruption it kills the workers first (they hold nothing: the parent writes every
  output), so shutting down never waits for a worker stuck on a queue lock.

In a worker (:func:`init_worker`, the pool's initializer): SIGINT is ignored (Ctrl-C reaches
the whole process group; the parent decides and stops the workers), SIGTERM ends it at once,
and it dies with its parent, however the parent ends (:func:`die_with_parent`).
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator

#: Linux ``prctl`` option: the signal a process gets when its parent thread ends.
PR_SET_PDEATHSIG = 1
#: How often (s) a worker without ``prctl`` checks that its parent is alive.
PARENT_POLL_S = 0.5
#: The signals that end a command cleanly.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Terminated(BaseException):
    """Raised in the main thread on SIGTERM (like :class:`KeyboardInterrupt` on SIGINT)."""


class _State:
    """The process that owns the handlers and the first stop signal it received."""

    owner_pid = os.getpid()
    received: int | None = None
    #: Inside :func:`signals_blocked`: a stop signal is recorded, and raised when it ends.
    deferring: bool = False


def on_signal(signum: int, frame) -> None:
    """SIGINT / SIGTERM in the command's process: raise the first, record the others.

    In a process forked from it that has not set its own handlers (a worker before
    :func:`init_worker` ran) the signal takes its default action instead.
    """
    if os.getpid() != _State.owner_pid:
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)
        return
    if _State.received is not None:
        return  # already stopping: let the clean-up finish
    _State.received = signum
    if _State.deferring:
        return  # raised when the block ends (signals_blocked)
    raise _exception(signum)


def _exception(signum: int) -> BaseException:
    return Terminated(signum) if signum == signal.SIGTERM else KeyboardInterrupt()


def signalled() -> int | None:
    """The stop signal this process received since :func:`signal_handlers` was entered."""
    return _State.received


def raise_if_signalled(signum: int | None = None) -> None:
    """Raise the stop signal's exception if one was received (and perhaps swallowed), or for
    ``signum`` if given (e.g. :func:`broken_pool_signal`)."""
    signum = _State.received if signum is None else signum
    if signum is not None:
        raise _exception(signum)


@contextlib.contextmanager
def signal_handlers() -> Iterator[None]:
    """Install :func:`on_signal` for SIGINT and SIGTERM; restore the previous handlers after.

    Installed explicitly (not inherited): a process started with SIGINT ignored (a background
    job of a script) still ends cleanly on it. Only in the main thread (elsewhere a no-op).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {}
    _State.owner_pid, _State.received = os.getpid(), None
    hook = sys.unraisablehook
    try:
        for signum in STOP_SIGNALS:
            previous[signum] = signal.signal(signum, on_signal)
        sys.unraisablehook = _quiet_unraisable(hook)
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        sys.unraisablehook = hook
        _State.received = None


def _quiet_unraisable(hook):
    """``sys.unraisablehook`` that drops the report of :func:`on_signal`'s own exception (a
    :class:`KeyboardInterrupt` or :class:`Terminated` raised while a stop signal was
    received, lost in a finalizer or a gc callback: it is raised again by
    :func:`raise_if_signalled`) and passes every other report to ``hook``."""
    def quiet(unraisable) -> None:
        if _State.received is not None and isinstance(unraisable.exc_value,
                                                      (KeyboardInterrupt, Terminated)):
            return
        hook(unraisable)
    return quiet


@contextlib.contextmanager
def signals_blocked() -> Iterator[None]:
    """Block SIGINT and SIGTERM in this thread (while workers are forked); a signal that
    arrived meanwhile is raised when the block ends.

    The mask is what a forked worker inherits, so it cannot die of a signal before
    :func:`init_worker` ran. In this process the mask alone is not enough: the kernel gives a
    signal sent to the process to any thread that does not block it (a pool's management
    thread, Dask's), and Python then runs :func:`on_signal` in the main thread at once. So
    :func:`on_signal` only records a signal inside the block, and the block raises it on its
    way out (unless the block already raised something else).
    """
    outer, before = _State.deferring, _State.received
    _State.deferring = True
    old = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS) \
        if hasattr(signal, "pthread_sigmask") else None
    try:
        yield
    finally:
        if old is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)  # a pending signal runs here
        _State.deferring = outer
    if not outer and before is None and _State.received is not None \
            and os.getpid() == _State.owner_pid:
        raise _exception(_State.received)


# ---------------------------------------------------------------------- in a worker
def init_worker(parent_pid: int) -> None:
    """Pool initializer: die with the parent, ignore SIGINT, SIGTERM ends, unblock both.

    Runs first in every worker (forked with both signals blocked, :func:`signals_blocked`).
    """
    die_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)


def die_with_parent(parent_pid: int) -> None:
    """End this process when its parent process ends, however it ends.

    On Linux ``prctl(PR_SET_PDEATHSIG, SIGKILL)``: the kernel kills this process when the
    parent's thread that forked it ends (SIGKILL of the parent included). Elsewhere (or if
    ``prctl`` fails) a daemon thread ends it within :data:`PARENT_POLL_S` once
    ``os.getppid()`` is no longer ``parent_pid``. A parent that died before this ran is
    caught too.
    """
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            libc = ctypes.CDLL(None, use_errno=True)
            if libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0:
                if os.getppid() != parent_pid:
                    os._exit(1)
                return
    threading.Thread(target=watch_parent, args=(parent_pid,), daemon=True,
                     name="auvpf-parent-watch").start()


def watch_parent(parent_pid: int, interval_s: float = PARENT_POLL_S) -> None:
    """End this process (exit code 1) once its parent is no longer ``parent_pid``."""
    while os.getppid() == parent_pid:
        time.sleep(interval_s)
    os._exit(1)


# ---------------------------------------------------------------------- stopping a pool
@contextlib.contextmanager
def quiet_thread(thread):
    """Within the block, an exception that ends ``thread`` is not printed (the other threads'
    go to the previous :func:`threading.excepthook`)."""
    previous = threading.excepthook

    def hook(args):
        if thread is None or args.thread is not thread:
            previous(args)

    threading.excepthook = hook
    try:
        yield
    finally:
        threading.excepthook = previous


def stop_pool(executor, kill: bool) -> None:
    """Shut a :class:`~concurrent.futures.ProcessPoolExecutor` down; with ``kill``, SIGKILL its
    workers first (after an interruption or a failure: their work is discarded anyway). The
    pool's manager thread may then fail on a worker it was still starting; the pool is
    discarded, so that thread's traceback is not printed (the run's own ``error:`` line is)."""
    if not kill:
        executor.shutdown(wait=True, cancel_futures=True)
        return
    with quiet_thread(getattr(executor, "_executor_manager_thread", None)):
        for process in list((getattr(executor, "_processes", None) or {}).values()):
            with contextlib.suppress(OSError, ValueError, AttributeError):
                process.kill()
        executor.shutdown(wait=True, cancel_futures=True)


def _exit_codes(executor) -> list[int]:
    """The non-zero exit codes of the pool's ended worker processes (``-N``: signal N)."""
    codes = []
    for process in list((getattr(executor, "_processes", None) or {}).values()):
        code = getattr(process, "exitcode", None)
        if code is not None and code != 0:
            codes.append(code)
    return codes


def _causes(codes: list[int]) -> list[int]:
    """The exit codes of the workers that broke the pool. Once one worker ended abruptly the
    pool itself ends the others with SIGTERM; those are not a cause unless they are all."""
    return [c for c in codes if c != -signal.SIGTERM] or codes


def worker_failure(executor) -> str:
    """What ended the pool's workers, in words (for a :class:`BrokenProcessPool`)."""
    words = [f"killed by signal {-code}" if code < 0 else f"exit code {code}"
             for code in _causes(_exit_codes(executor))]
    return ", ".join(dict.fromkeys(words)) or "ended abruptly"


def broken_pool_signal(executor, wait_s: float = 1.0) -> int | None:
    """After a :class:`BrokenProcessPool`: the stop signal behind it, if any.

    A signal sent to the process group (Ctrl-C, ``kill -TERM -PGID``, a batch system) may
    end a worker a moment before the parent handles its own; this waits up to ``wait_s`` for
    the parent's, and else counts workers all ended by SIGTERM or SIGINT as that signal. A
    worker ended otherwise (SIGKILL, the OOM killer, a crash) is no stop signal, even though
    the pool then ends the other workers with SIGTERM.
    """
    deadline = time.monotonic() + wait_s
    while _State.received is None and time.monotonic() < deadline:
        time.sleep(0.02)
    if _State.received is not None:
        return _State.received
    causes = _causes(_exit_codes(executor))
    if causes and all(-code in STOP_SIGNALS for code in causes):
        return -causes[0]
    return None
