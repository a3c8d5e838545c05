"""The command and its environment: SIGINT and SIGTERM (and their exit codes), standard
streams that never raise, and the one-line reports of internal errors and OS errors."""

from __future__ import annotations

import contextlib
import os
import sys
import traceback
from collections.abc import Iterator
from typing import TextIO

from ..workers import signal_handlers
from .common import _one_line

#: Exit codes of a run ended by SIGINT and by SIGTERM.
EXIT_SIGINT, EXIT_SIGTERM = 130, 143

# SIGINT / SIGTERM: one mechanism for the command and its worker processes (auvpf.workers)
_signal_handlers = signal_handlers


class _SafeStream:
    """A standard stream that never raises: what cannot be written is noted, not thrown.

    Characters the stream's encoding cannot show are written as backslash escapes. An
    ``OSError`` (a closed pipe, ``/dev/full``), or a write to a missing stream (``>&-``), is
    kept in :attr:`error` and later writes are dropped; the stream's file descriptor is then
    pointed at ``os.devnull``, so that Python's final flush has nothing to complain about.
    """

    def __init__(self, stream: TextIO | None):
        self.stream = stream
        self.error: str | None = None

    def write(self, text: str) -> int:
        if self.stream is None and text and self.error is None:
            self.error = "it is closed"
        if self.error is None:
            try:
                try:
                    self.stream.write(text)
                except UnicodeEncodeError:
                    encoding = getattr(self.stream, "encoding", None) or "ascii"
                    self.stream.write(text.encode(encoding, "backslashreplace")
                                      .decode(encoding))
            except (OSError, ValueError) as exc:  # ValueError: the stream was closed
                self._failed(exc)
        return len(text)

    def flush(self) -> None:
        if self.error is None and self.stream is not None:
            try:
                self.stream.flush()
            except (OSError, ValueError) as exc:
                self._failed(exc)

    def isatty(self) -> bool:
        try:
            return self.error is None and bool(self.stream.isatty())
        except (AttributeError, OSError, ValueError):
            return False

    def __getattr__(self, name: str):
        if name == "stream":
            raise AttributeError(name)
        return getattr(self.stream, name)

    def _failed(self, exc: BaseException) -> None:
        from ..io import os_error_text

        self.error = os_error_text(exc) if isinstance(exc, OSError) else str(exc)
        with contextlib.suppress(AttributeError, OSError, ValueError):
            fd = self.stream.fileno()
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, fd)
            os.close(devnull)


def _fill_closed_standard_fds() -> None:
    """Open ``os.devnull`` on file descriptors 0, 1 and 2 if they are closed (``>&-``).

    Otherwise the next file opened (a lock or an output file) would get the number and
    anything written to "stdout" would land in it.
    """
    for fd, mode in ((0, os.O_RDONLY), (1, os.O_WRONLY), (2, os.O_WRONLY)):
        try:
            os.fstat(fd)
        except OSError:
            with contextlib.suppress(OSError):
                new = os.open(os.devnull, mode)
                if new != fd:
                    os.dup2(new, fd)
                    os.close(new)


@contextlib.contextmanager
def _safe_standard_streams() -> Iterator[tuple[_SafeStream, _SafeStream]]:
    """``sys.stdout`` and ``sys.stderr`` as :class:`_SafeStream`\\ s; restored after."""
    saved = sys.stdout, sys.stderr
    stdout, stderr = _SafeStream(sys.stdout), _SafeStream(sys.stderr)
    sys.stdout, sys.stderr = stdout, stderr
    try:
        yield stdout, stderr
    finally:
        stdout.flush()
        stderr.flush()
        sys.stdout, sys.stderr = saved


def _internal_error(exc: BaseException, stderr: TextIO) -> int:
    """Report an unexpected exception on one line (its traceback first if AUVPF_DEBUG=1)."""
    if os.environ.get("AUVPF_DEBUG", "") not in ("", "0"):
        stderr.write("".join(traceback.format_exception(exc)))
    stderr.write(f"error: internal error: {type(exc).__name__}: {_one_line(exc)}\n")
    return 1


def _os_error_line(exc: OSError) -> str:
    from ..io import os_error_text

    where = ": ".join(os.fsdecode(f) for f in (exc.filename, exc.filename2) if f is not None)
    return f"error: {where + ': ' if where else ''}{_one_line(os_error_text(exc))}\n"
