"""Helpers for integration tests over real rclpy and real DDS between real processes.

- :func:`spawn` starts a node or script in a separate process (its output goes to a log file that
  :class:`Process` shows when a test fails), and stops it (SIGINT, then SIGKILL) on exit.
- :class:`RosPeer` is an rclpy node in the test process, spun by a background executor in its own
  context, with :meth:`RosPeer.wait_for` to wait for a condition with a timeout.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Callable, Sequence

REPO = Path(__file__).resolve().parents[1]
INSTALL_LIB = REPO / "install" / "bt_learner_ros" / "lib" / "bt_learner_ros"


class Process:
    """A child process with its combined output in ``log``."""

    def __init__(self, argv: Sequence[str], log: Path, env: dict[str, str] | None = None) -> None:
        self.argv = list(argv)
        self.log = log
        self._handle = open(log, "wb")
        self.popen = subprocess.Popen(
            self.argv, stdout=self._handle, stderr=subprocess.STDOUT, env=env or dict(os.environ),
            start_new_session=True,
        )

    def output(self) -> str:
        """What the process printed so far (also after it was stopped: the log file stays)."""
        if not self._handle.closed:
            self._handle.flush()
        try:
            return self.log.read_text(errors="replace")
        except OSError as err:
            return f"(no output: {err})"

    def alive(self) -> bool:
        return self.popen.poll() is None

    def kill9(self) -> None:
        os.killpg(self.popen.pid, signal.SIGKILL)
        self.popen.wait(timeout=10)

    def stop(self, timeout: float = 10.0) -> int:
        if self.popen.poll() is None:
            try:
                os.killpg(self.popen.pid, signal.SIGINT)
                self.popen.wait(timeout=timeout)
            except (subprocess.TimeoutExpired, ProcessLookupError):
                try:
                    os.killpg(self.popen.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                self.popen.wait(timeout=timeout)
        self._handle.close()
        return int(self.popen.returncode)

    def __enter__(self) -> "Process":
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def executable(name: str) -> str:
    """The installed console script ``name`` (what ``ros2 run bt_learner_ros <name>`` runs)."""
    path = INSTALL_LIB / name
    if not path.exists():
        raise FileNotFoundError(f"{path} is not installed: run scripts/bootstrap.sh")
    return str(path)


def spawn(argv: Sequence[str], tmp_path: Path, name: str, env: dict[str, str] | None = None) -> Process:
    """Start ``argv`` as a separate process logging to ``tmp_path/<name>.log``."""
    return Process(argv, tmp_path / f"{name}.log", env)


def python_module(module: str, *args: str) -> list[str]:
    """argv running ``python -m module args`` with this interpreter."""
    return [sys.executable, "-m", module, *args]


def wait_until(predicate: Callable[[], bool], timeout: float, interval: float = 0.02) -> bool:
    """Poll ``predicate`` until it is true or ``timeout`` seconds passed; returns its last value."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(interval)
    return bool(predicate())


def call_until_answered(client, request, timeout: float = 60.0, resend_every: float = 5.0):  # noqa: ANN001, ANN201
    """Call a service with a request that changes nothing twice over (refused, or idempotent) and resend
    it until one of the calls is answered; returns that answer (None after ``timeout`` seconds).

    ``wait_for_service`` only says the client's request reaches the server. The answer travels on a
    second topic, whose writer on the server side may not have discovered the client's reader yet: Fast
    DDS waits only briefly for it before sending, and on a loaded machine an answer can be lost that way.
    Once one answer arrived, the reply path is matched and later calls of the client are safe. Tests
    make such a call first (:func:`warm_up`) and then call normally.
    """
    if not client.wait_for_service(timeout_sec=timeout):
        return None
    deadline = time.monotonic() + timeout
    futures = []
    while time.monotonic() < deadline:
        futures.append(client.call_async(request))
        if wait_until(lambda: any(f.done() for f in futures), min(resend_every, deadline - time.monotonic())):
            return next(f for f in futures if f.done()).result()
    return None


def warm_up(client, request, log: Callable[[], str], timeout: float = 60.0):  # noqa: ANN001, ANN201
    """:func:`call_until_answered` for a harmless ``request``, failing the test (with ``log()``) when no
    answer comes; returns the answer."""
    answer = call_until_answered(client, request, timeout)
    assert answer is not None, f"service {client.srv_name} never answered\n{log()}"
    return answer


class RosPeer:
    """An rclpy node of the test process, spinning in a background thread in its own context."""

    def __init__(self, name: str) -> None:
        import rclpy
        from rclpy.executors import MultiThreadedExecutor

        self._rclpy = rclpy
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = MultiThreadedExecutor(num_threads=2, context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        try:
            self.executor.spin()
        except Exception:  # the context was shut down under it
            pass

    def wait_for(self, predicate: Callable[[], bool], timeout: float) -> bool:
        return wait_until(predicate, timeout)

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=2.0)
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)
        self._thread.join(timeout=5.0)

    def __enter__(self) -> "RosPeer":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
