"""workers.quiet_thread: a discarded pool's manager thread fails without a traceback."""

from __future__ import annotations

import threading

from auvpf.workers import quiet_thread


def _fail():
    raise RuntimeError("a worker it was starting is gone")


def test_only_the_given_threads_exception_is_silenced(monkeypatch):
    seen = []
    monkeypatch.setattr(threading, "excepthook", lambda args: seen.append(args.thread.name))
    quiet = threading.Thread(target=_fail, name="manager")
    other = threading.Thread(target=_fail, name="other")
    with quiet_thread(quiet):
        quiet.start()
        quiet.join()
        other.start()
        other.join()
    assert seen == ["other"]
    after = threading.Thread(target=_fail, name="after")  # the hook is restored
    after.start()
    after.join()
    assert seen == ["other", "after"]
