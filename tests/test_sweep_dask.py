"""Dask messages of ``auvpf sweep``: each failure is one clear ``error:`` line.

* ``--dask ''`` says what ``--dask`` takes (not "empty file name");
* a service on the port that is not Dask (a tiny TCP server on 127.0.0.1 sending garbage)
  is named as such (not "Unable to allocate 3.07 EiB");
* losing the Dask worker that runs a batch is exit 1 with a line saying so and that the
  finished runs are kept (not ``internal error: FutureCancelledError``);
* Ctrl-C (SIGINT to the whole process group) on ``--dask local`` prints one line, exit 130.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import yaml

from auvpf import cli, parallel
from auvpf.studies import engine as engine_module

pytest.importorskip("distributed")
SRC = str(Path(__file__).resolve().parents[1] / "src")


@pytest.fixture
def spec(tmp_path):
    (tmp_path / "m.yaml").write_text(yaml.safe_dump(
        {"name": "m", "waypoints": [[0, 0, 0], [12, 0, 1]]}))
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump({"missions": ["m.yaml"], "methods": ["los"],
                                    "samples": 30, "max_time_s": 200,
                                    "uncertainty": {"current_estimate": {"bias_mps": 0.01}}}))
    return path


@pytest.mark.parametrize("address", ["", "  ", "tcp://a b:1"])
def test_blank_dask_address(spec, tmp_path, capsys, address):
    assert cli.main(["sweep", str(spec), "--out", str(tmp_path / "o"),
                     f"--dask={address}"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --dask: expected 'local' or a scheduler address such as "
                          "tcp://HOST:8786") and err.count("\n") == 1, err
    assert "file name" not in err and not (tmp_path / "o").exists()


def test_a_service_that_is_not_dask(spec, tmp_path, capsys):
    server = socket.create_server(("127.0.0.1", 0))
    port = server.getsockname()[1]

    def serve():
        while True:
            try:
                conn, _ = server.accept()
            except OSError:
                return
            with conn:
                try:
                    conn.sendall(b"HTTP/1.0 200 OK\r\nServer: not-dask\r\n\r\n" + b"\xff" * 64)
                    conn.recv(1024)
                except OSError:
                    pass

    threading.Thread(target=serve, daemon=True).start()
    try:
        address = f"tcp://127.0.0.1:{port}"
        assert cli.main(["sweep", str(spec), "--out", str(tmp_path / "o"),
                         "--dask", address]) == 2
    finally:
        server.close()
    err = capsys.readouterr().err
    assert err == (f"error: --dask: the service at '{address}' does not speak the Dask "
                   f"protocol (is it a Dask scheduler? start one with: dask scheduler)\n")
    assert not (tmp_path / "o").exists()


class FutureCancelledError(Exception):
    """Named as distributed's: what a future of a lost worker raises."""


class _Future:
    def __init__(self, rows):
        self.rows = rows

    def result(self):
        if self.rows is None:
            raise FutureCancelledError("key x cancelled for reason: lost dependencies")
        return self.rows

    def cancel(self):
        pass


def test_losing_the_only_dask_worker_is_one_line(spec, tmp_path, monkeypatch, capsys):
    """The first batch finishes, the worker is lost during the second: exit 1, one line,
    the finished batch kept."""
    import distributed

    from auvpf.studies.runs import run_batch

    class Client:
        def __init__(self, spec):
            self.spec, self.calls = spec, 0

        def submit(self, fn, spec_future, batch, pure):
            self.calls += 1
            return _Future(run_batch(self.spec, batch) if self.calls == 1 else None)

    def make_engine(spec_, jobs, dask=None, runs=None):
        engine = object.__new__(parallel.DaskEngine)
        engine.task, engine.context, engine.address = run_batch, spec_, dask
        engine.cluster, engine.local = None, False
        engine.client, engine._context_future, engine.workers = Client(spec_), None, 1
        return engine

    monkeypatch.setattr(engine_module, "make_engine", make_engine)
    monkeypatch.setattr(distributed, "as_completed", iter)
    out = tmp_path / "o"
    assert cli.main(["sweep", str(spec), "--out", str(out), "--dask", "tcp://h:8786"]) == 1
    err = "".join(x for x in capsys.readouterr().err.splitlines(True)
                  if not x.startswith("sweep: "))  # the progress lines
    assert err.startswith("error: the Dask worker running a batch was lost "
                          "(FutureCancelledError: "), err
    assert err.count("\n") == 1 and "internal error" not in err
    kept = len(list((out / "parts").glob("part-*.parquet")))
    assert kept == 1 and "runs are kept in" in err and "run the same command again" in err


@pytest.mark.slow
def test_ctrl_c_on_dask_local_is_one_line(spec, tmp_path):
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "auvpf", "sweep", str(spec), "--out",
                             str(out), "--jobs", "2", "--dask", "local"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True,
                            env={**os.environ, "PYTHONPATH": SRC, "MPLBACKEND": "Agg"})
    try:
        deadline = time.monotonic() + 180
        while not (out / "parts").is_dir():  # the cluster is up, the batches submitted
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "the sweep did not start"
            time.sleep(0.05)
        time.sleep(1.0)
        os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does
        stdout, stderr = proc.communicate(timeout=90)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130, stderr
    lines = [x for x in stderr.splitlines() if not x.startswith("sweep: ")]
    assert len(lines) == 1 and lines[0].startswith("error: interrupted (SIGINT)"), stderr


def test_without_dask_the_line_says_how_to_install_it(spec, tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed fails
    assert cli.main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--dask", "local"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --dask: needs Dask distributed") and err.count("\n") == 1
    assert "pip install '.[cluster]' in a clone" in err and "'auvpf[cluster]'" not in err


def test_local_workers_log_nothing_to_the_terminal(tmp_path):
    """A local cluster's workers share the command's stderr: an error a worker logs (as at a
    Ctrl-C's shutdown, "Failed to communicate with scheduler during heartbeat" with its
    traceback) must not reach it; the parent reports failures itself."""
    script = (
        "import logging\n"
        "from auvpf.parallel import DaskEngine\n"
        "engine = DaskEngine(len, None, 'local', 1)\n"
        "engine.client.run(lambda: logging.getLogger('distributed.worker').error('w-probe'))\n"
        "engine.close()\n"
        "print('done')\n")
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=180, env={**os.environ, "PYTHONPATH": SRC})
    assert proc.returncode == 0 and proc.stdout.strip() == "done", proc.stderr
    assert "w-probe" not in proc.stderr, proc.stderr


def test_a_local_cluster_next_to_another_says_nothing(tmp_path):
    """With port 8787 taken (another Dask cluster, a second sweep at once) the local cluster
    starts without distributed's "Port 8787 is already in use" warning on stderr (a CI run
    printed it inside the Ctrl-C test's one error line): its scheduler's HTTP server takes a
    free port."""
    import socket

    holder = socket.socket()
    try:
        holder.bind(("", 8787))
        holder.listen()
    except OSError:
        pass  # already taken: the condition under test holds anyway
    script = (
        "from auvpf.parallel import DaskEngine\n"
        "engine = DaskEngine(len, None, 'local', 1)\n"
        "port = engine.cluster.scheduler.http_server.port\n"
        "engine.close()\n"
        "print('done', port)\n")
    try:
        proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                              timeout=180, env={**os.environ, "PYTHONPATH": SRC})
    finally:
        holder.close()
    assert proc.returncode == 0 and proc.stdout.startswith("done "), proc.stderr
    assert int(proc.stdout.split()[1]) != 8787
    assert "already in use" not in proc.stderr and "Warning" not in proc.stderr, proc.stderr
