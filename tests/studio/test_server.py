"""studio.server's command-line runner, without a viser server: a stand-in studio and a
SIGTERM sent to this process once the runner's handler is in place."""

from __future__ import annotations

import os
import signal
import threading
import time
from typing import Any

import pytest

from studio.server import run_until_signal


class FakeStudio:
    def __init__(self) -> None:
        self.events: list[str] = []
        self.url = "not started"

    def start(self) -> FakeStudio:
        self.events.append("start")
        self.url = "http://127.0.0.1:1234"  # known only once started (port 0)
        return self

    def stop(self) -> None:
        self.events.append("stop")


def _sigterm_once_handled() -> threading.Thread:
    """SIGTERM this process as soon as run_until_signal has installed its handler."""
    assert threading.current_thread() is threading.main_thread()
    before = signal.getsignal(signal.SIGTERM)

    def run() -> None:
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            if signal.getsignal(signal.SIGTERM) != before:
                os.kill(os.getpid(), signal.SIGTERM)
                return
            time.sleep(0.01)

    t = threading.Thread(target=run, daemon=True)
    t.start()
    return t


def _run(studio: FakeStudio, banner: Any, **kw: Any) -> int:
    before = signal.getsignal(signal.SIGTERM)
    killer = _sigterm_once_handled()
    try:
        return run_until_signal(studio, host="127.0.0.1", banner=banner, **kw)
    finally:
        killer.join(10.0)
        assert signal.getsignal(signal.SIGTERM) == before  # handler restored


def test_banner_lines_are_printed(capsys: pytest.CaptureFixture[str]) -> None:
    # regression: run_until_signal used to call banner() on the list its signature asked
    # for (TypeError after start, and the started studio was never stopped)
    st = FakeStudio()
    assert _run(st, ["Hybrid Planner Studio: somewhere", "second line"]) == 0
    assert capsys.readouterr().out.splitlines() == [
        "Hybrid Planner Studio: somewhere",
        "second line",
    ]
    assert st.events == ["start", "stop"]


def test_banner_function_runs_after_start(capsys: pytest.CaptureFixture[str]) -> None:
    st = FakeStudio()
    stopped: list[str] = []
    rc = _run(st, lambda: [f"Hybrid Planner Studio: {st.url}"], on_stop=lambda: stopped.append("x"))
    assert rc == 0
    assert capsys.readouterr().out.strip() == "Hybrid Planner Studio: http://127.0.0.1:1234"
    assert st.events == ["start", "stop"] and stopped == ["x"]


def test_failing_banner_still_stops_the_studio() -> None:
    st = FakeStudio()

    def banner() -> list[str]:
        raise RuntimeError("no banner")

    before = signal.getsignal(signal.SIGTERM)
    with pytest.raises(RuntimeError, match="no banner"):
        run_until_signal(st, host="127.0.0.1", banner=banner)
    assert st.events == ["start", "stop"]
    assert signal.getsignal(signal.SIGTERM) == before


def test_start_failure_returns_2(capsys: pytest.CaptureFixture[str]) -> None:
    class Busy(FakeStudio):
        def start(self) -> FakeStudio:
            raise OSError("address in use")

    st = Busy()
    assert run_until_signal(st, host="127.0.0.1", banner=["never"]) == 2
    assert "cannot start the studio server: address in use" in capsys.readouterr().err
    assert st.events == []
