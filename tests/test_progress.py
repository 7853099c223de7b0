"""Progress bars do not flood a log: written to a file or a pipe, a bar refreshes at most every
LOG_INTERVAL_S seconds; on a terminal it refreshes as tqdm always does."""

import io

import pytest
import tqdm.std

from trajsynth.progress import LOG_INTERVAL_S, progress_bar


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.fixture
def clock(monkeypatch):
    """tqdm's clock, advanced by hand: a long loop without the wait."""
    now = [0.0]
    monkeypatch.setattr(tqdm.std, "time", lambda: now[0])
    return now


def refreshes(stream: io.StringIO) -> int:
    # tqdm starts each refresh of a bar with a carriage return; a log keeps every one as a line
    return stream.getvalue().count("\r")


def run_loop(stream, clock, seconds=120.0, steps=12_000, **kw):
    for _ in progress_bar(range(steps), file=stream, desc="work", **kw):
        clock[0] += seconds / steps


def test_a_long_loop_writes_a_handful_of_lines_to_a_log(clock):
    log = io.StringIO()
    run_loop(log, clock)  # two minutes of work, 100 steps a second
    assert refreshes(log) <= 120 / LOG_INTERVAL_S + 2  # one every LOG_INTERVAL_S, plus the first and the last
    assert "12000/12000" in log.getvalue()  # the last state is written


def test_a_terminal_gets_the_live_refresh(clock):
    terminal = Terminal()
    run_loop(terminal, clock)
    assert refreshes(terminal) > 10 * (120 / LOG_INTERVAL_S)  # tqdm's own 0.1 s interval


def test_a_longer_interval_asked_for_is_kept(clock):
    log = io.StringIO()
    run_loop(log, clock, mininterval=30.0)
    assert refreshes(log) <= 120 / 30 + 2


def test_show_none_is_silent_off_a_terminal_and_false_always(clock):
    for stream, show in ((io.StringIO(), None), (Terminal(), False)):
        run_loop(stream, clock, steps=100, show=show)
        assert stream.getvalue() == ""
    terminal = Terminal()
    run_loop(terminal, clock, steps=100, show=None)
    assert "100/100" in terminal.getvalue()
