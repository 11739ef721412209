"""Tests of specbasis.progress: the steps the library reports and the stderr line showing them.

No assertion is on how long anything takes: the display's delays are set to zero where a
line must appear at once, and the heartbeat is awaited on a condition, not a clock.
"""

from __future__ import annotations

import io
import os
import re
import threading
import time

import pytest

from specbasis import progress


class _Stream(io.StringIO):
    """A stderr stand-in: a terminal or not, and an event set at each write."""

    def __init__(self, tty: bool = False):
        super().__init__()
        self.tty = tty
        self.written = threading.Event()

    def isatty(self):
        return self.tty

    def write(self, s):
        n = super().write(s)
        self.written.set()
        return n


@pytest.fixture
def at_once(monkeypatch):
    """Every report drawn at once: no delay before the first line, none between lines."""
    monkeypatch.setattr(progress, "LINE_EVERY", 0.0)
    monkeypatch.setattr(progress, "TTY_EVERY", 0.0)


def test_a_counted_step_shows_its_count_and_a_finished_stage_says_so(at_once):
    stream = _Stream()
    with progress.showing("always", stream, after=0.0):
        progress.stage("reading x.uff")
        progress.stage("identify")
        with progress.step("exact sweep", total=400, unit="lines") as s:
            s.update(100)
    lines = stream.getvalue().splitlines()
    assert "] reading x.uff: done in " in lines[1]  # the first stage ends, the next begins
    assert any(line.endswith("] identify: exact sweep 100/400 lines (25 %)") for line in lines)
    assert "] identify: done in " in lines[-1]  # the last stage ends with the display
    assert all(line.startswith("[") for line in lines)


def test_phases_replace_each_other_and_end_with_their_function(at_once):
    stream = _Stream()

    @progress.scoped
    def pipeline():
        progress.phase("linear estimates")
        progress.phase("refinement")
        with progress.step("fit", total=60, bound=True, unit="steps") as s:
            s.update(3, detail="relative change 1.0e-03")

    def unscoped():  # a function whose warnings count frames: no decorator
        progress.phase("band FRF error of 'irs'")

    with progress.showing("always", stream, after=0.0):
        progress.stage("identify damping")
        pipeline()
        progress.phase("checks")  # the function's phases are over: the stage's own
        progress.stage("condense")
        unscoped()
        progress.stage("writing")  # ends the stage and the phase left in it
    text = stream.getvalue()
    assert "identify damping: linear estimates" in text
    assert ("identify damping: refinement: fit 3 of at most 60 steps, relative change "
            "1.0e-03") in text
    assert "linear estimates: refinement" not in text  # replaced, not nested
    assert "identify damping: checks" in text and "refinement: checks" not in text
    assert "] condense: band FRF error of 'irs'" in text
    assert "identify damping: done in" in text and "] writing" in text
    assert "writing: band FRF" not in text and "condense: done in" in text
    assert progress.under_way() == []  # nothing outlives the display


def test_a_muted_call_hides_its_steps_not_its_callers(at_once):
    stream = _Stream()
    with progress.showing("always", stream, after=0.0):
        progress.stage("identify")
        with progress.shown(False), progress.step("modal start fit", total=20) as s:
            s.update(5)
    text = stream.getvalue()
    assert "identify" in text and "modal start fit" not in text


def test_the_estimate_extrapolates_the_rate_so_far():
    s = progress.Step("exact sweep", total=400, unit="lines")
    s.done, s.t0 = 100, time.perf_counter() - 20.0
    # 100 lines in 20 s: 300 more in about 60 s (the clock moved on a little meanwhile).
    assert s.left(time.perf_counter()) in ("about 60 s left", "about 61 s left")
    fit = progress.Step("fit", total=60, bound=True)
    fit.done, fit.t0 = 10, time.perf_counter() - 10.0
    # A bound (iterations that may stop sooner) gives a bound: 50 steps of 1 s at most.
    assert fit.left(time.perf_counter()).startswith("at most 50 s")
    assert progress.Step("report").left(time.perf_counter()) is None  # nothing counted


def test_the_heartbeat_shows_a_step_that_reports_nothing(monkeypatch):
    """One LAPACK call, a figure drawn: its seconds are shown while it runs."""
    monkeypatch.setattr(progress, "HEARTBEAT", 0.05)
    monkeypatch.setattr(progress, "LINE_EVERY", 0.0)
    stream = _Stream()
    with progress.showing("always", stream, after=0.0):
        with progress.step("one long LAPACK call"):
            stream.written.clear()
            # The step reports nothing; the line comes from the heartbeat thread.
            assert stream.written.wait(timeout=60)
    assert "one long LAPACK call" in stream.getvalue()


@pytest.mark.parametrize("mode", ["auto", "never"])
def test_nothing_is_shown_off_a_terminal_unless_asked(at_once, mode):
    stream = _Stream(tty=False)
    with progress.showing(mode, stream, after=0.0):
        progress.stage("identify")
        with progress.shown(None), progress.step("fit", total=10) as s:
            s.update(5)
    assert stream.getvalue() == ""


def test_a_display_that_is_off_keeps_a_function_from_showing_its_own(at_once, monkeypatch):
    """--no-progress on a terminal: a function's progress=None defers to it."""
    terminal = _Stream(tty=True)
    monkeypatch.setattr("sys.stderr", terminal)
    with progress.showing("never", terminal, after=0.0):
        with progress.shown(None), progress.step("fit", total=10) as s:
            s.update(5)
    assert terminal.getvalue() == ""
    # Without a display, progress=None shows on a terminal (once AFTER has passed) ...
    monkeypatch.setattr(progress, "AFTER", 0.0)
    with progress.shown(None), progress.step("fit", total=10) as s:
        s.update(5)
    assert "fit 5/10" in terminal.getvalue()
    # ... and progress=True everywhere, a pipe too.
    pipe = _Stream(tty=False)
    monkeypatch.setattr("sys.stderr", pipe)
    with progress.shown(True), progress.step("fit", total=10) as s:
        s.update(5)
    assert "fit 5/10" in pipe.getvalue()


def test_on_a_terminal_the_line_is_redrawn_cut_to_its_width_and_cleared(at_once, monkeypatch):
    monkeypatch.setattr(progress.shutil, "get_terminal_size",
                        lambda fallback: os.terminal_size((41, 24)))
    terminal = _Stream(tty=True)
    with progress.showing("always", terminal, after=0.0):
        with progress.step("a step whose description is much too long", total=10) as s:
            s.update(1)
            s.update(2)
            with progress.paused():  # what goes to stdout goes on a line of its own
                cleared = terminal.getvalue()
    drawn = [part for part in terminal.getvalue().split("\r") if part.strip()]
    # Redrawn in place (no newline), never wider than the terminal: a wrapped line could
    # not be overwritten. The middle is cut.
    assert len(drawn) >= 3 and all(len(part.rstrip()) <= 40 for part in drawn)
    assert all("\n" not in part for part in drawn[:-1]) and "..." in drawn[0]
    assert cleared.endswith("\r" + " " * len(drawn[-2]) + "\r")
    # The finished top-level step leaves one line saying so, ended by a newline.
    assert re.search(r": done in \d+\.\d s\n$", drawn[-1])


def test_steps_of_another_thread_are_not_shown(at_once):
    stream = _Stream()

    def worker():
        with progress.step("a worker's fit", total=10) as s:
            s.update(5)

    with progress.showing("always", stream, after=0.0):
        progress.stage("bootstrap")
        thread = threading.Thread(target=worker)
        thread.start()
        thread.join()
    assert "bootstrap" in stream.getvalue() and "worker" not in stream.getvalue()


def test_a_stream_that_breaks_stops_the_display_not_the_work(at_once):
    class Closed(_Stream):
        def write(self, s):
            raise ValueError("I/O operation on closed file")

    with progress.showing("always", Closed(), after=0.0):
        with progress.step("fit", total=10) as s:
            s.update(5)  # no exception


def test_a_stage_ended_by_an_interrupt_does_not_say_it_is_done(at_once):
    stream = _Stream()
    with pytest.raises(KeyboardInterrupt):
        with progress.showing("always", stream, after=0.0):
            progress.stage("identify")
            with progress.step("fit", total=10) as s:
                s.update(1)
                raise KeyboardInterrupt
    assert "identify: fit 1/10" in stream.getvalue()
    assert "done in" not in stream.getvalue()
    assert progress.under_way() == []


def test_phases_without_a_display_leave_nothing_behind(at_once):
    """A function that is not scoped marks phases: with nobody showing them, none is kept,
    so that a later display does not start under stale ones."""
    progress.phase("the starts")
    progress.stage("a command's stage")
    assert progress.under_way() == []
    stream = _Stream()
    with progress.showing("always", stream, after=0.0):
        progress.stage("identify")
        with progress.step("fit", total=10) as s:
            s.update(1)
    assert "] identify: fit 1/10" in stream.getvalue()


def test_a_callable_progress_is_called_with_each_stage_and_the_refinement_counts():
    import numpy as np

    from specbasis import ResponseData, add_noise, identify_damping
    from specbasis.examples import random_system

    system = random_system(4, rng=2, damping="viscous")
    wn = system.natural_frequencies()
    w = np.linspace(0.5 * wn[0], 1.2 * wn[-1], 200)
    data = ResponseData.from_frf(add_noise(system.frf(w), 0.02, rng=3), w)
    seen = []
    identify_damping(data, system.M, system.K, progress=lambda *a: seen.append(a))
    names = [name for name, _, _ in seen]
    assert names[0].startswith("spectral basis of X")  # the stages, in order, from the first
    assert any(n.startswith("refinement") for n in names)
    fits = [(d, t) for name, d, t in seen if name == "fit"]
    assert fits
    # Each fit (a new one starts at 0: screening the starts, then the best in full)
    # reports its most steps (max_iter) as total and a count of steps that only grows.
    runs: list = []
    for d, t in fits:
        if d == 0:
            runs.append([])
        runs[-1].append((d, t))
    for run in runs:
        done, totals = [d for d, _ in run], {t for _, t in run}
        assert len(totals) == 1 and done == sorted(done) and 1 <= done[-1] <= totals.pop()
    assert {run[0][1] for run in runs} >= {60}  # the full fit's max_iter
    # Nothing is shown on stderr and the phases are not left under way.
    assert progress.under_way() == []


def test_a_progress_callback_that_raises_stops_the_identification():
    import numpy as np

    from specbasis import ResponseData, identify_damping
    from specbasis.examples import random_system

    system = random_system(3, rng=2, damping="viscous")
    w = np.linspace(0.3, 5.0, 100)
    data = ResponseData.from_frf(system.frf(w), w)

    def stop(name, done, total):
        if name == "fit" and done >= 1:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        identify_damping(data, system.M, system.K, progress=stop)
    assert progress.under_way() == []


def test_a_progress_that_is_neither_a_flag_nor_a_callable_is_refused():
    import numpy as np

    from specbasis import ResponseData, SpecbasisError, identify_damping
    from specbasis.examples import random_system

    system = random_system(3, rng=2, damping="viscous")
    w = np.linspace(0.3, 5.0, 50)
    with pytest.raises(SpecbasisError, match="progress: expected None"):
        identify_damping(ResponseData.from_frf(system.frf(w), w), system.M, system.K,
                         progress="yes")
