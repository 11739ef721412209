"""Progress of long steps: what the library's loops report, and the stderr line showing it.

The library reports; whoever runs it decides whether anything is shown. A long loop
reports its step and its count, ``with step("exact sweep", total=n, unit="lines") as s:``
then ``s.update(done)``; a function that goes through stages marks each with
:func:`phase` (the next phase ends the previous one; :func:`scoped` ends the last one
when the function returns). Reporting costs little (a clock read, a lock), and
nothing is printed unless a display is on.

Phases are kept only while a display of the thread's steps is on; it ends those left
under way when it closes.

A display (:func:`showing`: the command line's ``--progress``; :func:`shown`: a
function's ``progress=True``) prints the steps under way on stderr once the run has
taken :data:`AFTER` seconds — on a terminal one self-overwriting line, redrawn every
second; elsewhere a plain line every :data:`LINE_EVERY` seconds. A heartbeat thread
redraws it, so a step with no loop to report from (one LAPACK call, a figure being
drawn) still shows its seconds growing; where the work is counted (sweep lines,
refinement steps, figures) the line says how much is left. A top-level stage that took
:data:`AFTER` seconds or more leaves one line saying so when it ends. Text written to
stdout while the terminal line is up goes through :func:`paused`, which clears it first,
so that the two never share a line.

A function's ``progress=`` may also be a callable, ``progress(name, done, total)``:
it is called when a step or phase starts (``done`` 0) and whenever its count changes
(``total`` None when the work is not counted; for the refinement's steps it is the
most iterations, which the fit may stop before), in the calling thread; an exception
it raises (KeyboardInterrupt, a user's own to cancel) stops the work and propagates.

Steps belong to the thread that enters them; a display shows those of the thread that
switched it on (worker threads' steps are not shown; their caller reports their count).
"""

from __future__ import annotations

import contextlib
import functools
import math
import shutil
import threading
import time
from collections.abc import Iterator

__all__ = ["AFTER", "LINE_EVERY", "Step", "advance", "calling", "check", "count", "paused",
           "phase", "scoped", "shown", "showing", "stage", "step", "under_way"]

#: A run is shown once it has taken this long (s): a command that ends sooner prints nothing.
AFTER = 2.0
#: Least time between two lines when stderr is not a terminal (s).
LINE_EVERY = 5.0
#: Least time between two redraws of a terminal line (s).
TTY_EVERY = 0.25
#: Period of the heartbeat that redraws the line while a step reports nothing (s).
HEARTBEAT = 1.0

_LOCK = threading.RLock()
_LOCAL = threading.local()
_DISPLAY: _Display | None = None


class Step:
    """One step under way: its name, how much of its work is done, and since when.

    Attributes
    ----------
    name : str
        What is being done (``"refinement"``, ``"band FRF error of 'irs'"``).
    total : int or None
        The count of work, when known.
    bound : bool
        ``total`` is a bound (iterations that may stop sooner), not the count.
    unit : str
        What is counted (``"lines"``, ``"steps"``, ``"figures"``).
    done : int
        How much of ``total`` is done.
    detail : str
        A word on the state (``"relative change 3e-04"``), shown after the count.
    """

    __slots__ = ("name", "total", "bound", "unit", "done", "detail", "t0", "kind")

    def __init__(self, name: str, total: int | None = None, *, bound: bool = False,
                 unit: str = "", kind: str = "step"):
        self.name = name
        self.total = None if total is None else int(total)
        self.bound = bound
        self.unit = unit
        self.done = 0
        self.detail = ""
        self.t0 = time.perf_counter()
        # "step" (a with-block), "phase" (until the next phase), "stage" (a command's, until
        # its next stage), "frame" (a function's phases, not shown), "mute" (nothing
        # inside it is shown).
        self.kind = kind

    def update(self, done: int | None = None, *, total: int | None = None,
               detail: str | None = None, name: str | None = None) -> None:
        """Set what is done (and, when they change, the total, the detail or the name)."""
        if done is not None:
            self.done = int(done)
        if total is not None:
            self.total = int(total)
        if detail is not None:
            self.detail = detail
        if name is not None:
            self.name = name
        _notify(self)
        display = _DISPLAY
        if display is not None and display.enabled:
            display.refresh()

    def advance(self, n: int = 1, *, detail: str | None = None) -> None:
        """One more (or ``n`` more) of the work done."""
        self.update(self.done + n, detail=detail)

    def text(self) -> str:
        """The step as the line shows it: ``"exact sweep 120/400 lines (30 %)"``."""
        out = self.name
        if self.total is not None:
            unit = f" {self.unit}" if self.unit else ""
            if self.bound:
                out += f" {self.done} of at most {self.total}{unit}"
            else:
                out += f" {self.done}/{self.total}{unit}"
                if self.total > 0:
                    out += f" ({100 * self.done / self.total:.0f} %)"
        if self.detail:
            out += f", {self.detail}"
        return out

    def left(self, now: float) -> str | None:
        """``"about 40 s left"`` from the rate so far, or None before it is known."""
        if self.total is None or not 0 < self.done < self.total:
            return None
        took = now - self.t0
        if took < 1.0:
            return None
        seconds = took * (self.total - self.done) / self.done
        return f"{'at most ' if self.bound else 'about '}{_duration(seconds)} left"


def _duration(seconds: float) -> str:
    if seconds < 10:
        return f"{seconds:.1f} s"
    if seconds < 100:
        return f"{seconds:.0f} s"
    if seconds < 6000:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def under_way() -> list[Step]:
    """The steps under way in this thread, outermost first (a copy of the list)."""
    return list(_stack())


def _stack() -> list[Step]:
    """The steps under way in this thread, outermost first."""
    stack = getattr(_LOCAL, "stack", None)
    if stack is None:
        stack = _LOCAL.stack = []
    return stack


def _remove(stack: list[Step], entry: Step, finished: bool = True) -> None:
    """End ``entry`` and every step inside it; a top-level stage that finished (did not
    end by an exception) leaves its line."""
    with _LOCK:
        if entry not in stack:
            return
        at = stack.index(entry)
        display = _DISPLAY
        if finished and display is not None and display.stack is stack:
            display.ended(stack, at)
        del stack[at:]


def _notify(entry: Step) -> None:
    """Call this thread's callbacks (:func:`calling`) with the step's count."""
    callbacks = getattr(_LOCAL, "callbacks", None)
    if callbacks and entry.kind not in ("frame", "mute") and not _muted():
        for callback in callbacks:
            callback(entry.name, entry.done, entry.total)


def _muted() -> bool:
    return any(s.kind == "mute" for s in _stack())


def _push(entry: Step) -> Step:
    _notify(entry)
    with _LOCK:
        _stack().append(entry)
    display = _DISPLAY
    if display is not None and display.enabled:
        display.refresh()
    return entry


@contextlib.contextmanager
def step(name: str, total: int | None = None, *, bound: bool = False,
         unit: str = "") -> Iterator[Step]:
    """A step for the duration of a ``with`` block (see :class:`Step` for the arguments)."""
    entry = _push(Step(name, total, bound=bound, unit=unit))
    finished = False
    try:
        yield entry
        finished = True
    finally:
        _remove(_stack(), entry, finished)


def phase(name: str, total: int | None = None, *, bound: bool = False,
          unit: str = "", kind: str = "phase") -> Step:
    """The next stage of the enclosing step, stage or function (see :func:`scoped`).

    Ends the previous phase of the same step, and whatever runs inside it. Without a
    display of this thread's steps a phase is not kept (nothing would end the last
    one of a function that is not :func:`scoped`).
    """
    with _LOCK:
        stack = _stack()
        if _DISPLAY is None or _DISPLAY.stack is not stack:
            entry = Step(name, total, bound=bound, unit=unit, kind=kind)
            _notify(entry)
            return entry
        base = 0
        for k in range(len(stack) - 1, -1, -1):
            if stack[k].kind != "phase" and (kind == "phase" or stack[k].kind != "stage"):
                base = k + 1
                break
        if base < len(stack):
            _remove(stack, stack[base])
        return _push(Step(name, total, bound=bound, unit=unit, kind=kind))


def stage(name: str, total: int | None = None, *, unit: str = "") -> Step:
    """A stage of a command (``Output.stage``): it ends the previous stage and whatever
    ran in it; the phases of the functions it calls run inside it.

    A library function that marks phases without :func:`scoped` (one whose warnings
    count its callers' frames, which a decorator would shift) leaves its last phase
    under way until the command's next stage.
    """
    return phase(name, total, unit=unit, kind="stage")


def _counting(unit: str) -> Step | None:
    """The innermost step of this thread that counts ``unit``."""
    return next((s for s in reversed(_stack()) if s.unit == unit and s.kind != "mute"), None)


def count(unit: str, total: int) -> None:
    """Say how many ``unit`` the innermost step counting them has to do (a report's figures)."""
    found = _counting(unit)
    if found is not None:
        found.update(total=total)


def advance(unit: str) -> None:
    """One more ``unit`` done, for the innermost step counting them (none: nothing happens).

    For work done deep inside a step that its caller counts: a report's builder
    counts its figures, :meth:`specbasis.html_report.HtmlReport.figure` advances.
    """
    found = _counting(unit)
    if found is not None:
        found.advance()


def scoped(fn):
    """Decorator: the phases ``fn`` marks end when it returns (none outlive the call)."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        frame = _push(Step("", kind="frame"))
        try:
            return fn(*args, **kwargs)
        finally:
            _remove(_stack(), frame)

    return wrapper


@contextlib.contextmanager
def calling(callback) -> Iterator[None]:
    """Call ``callback(name, done, total)`` on this thread's steps in the ``with`` block."""
    callbacks = getattr(_LOCAL, "callbacks", None)
    if callbacks is None:
        callbacks = _LOCAL.callbacks = []
    callbacks.append(callback)
    try:
        yield
    finally:
        callbacks.remove(callback)


def check(progress, name: str = "progress"):
    """``progress`` if it is None, True, False or a callable; else a SpecbasisError."""
    if progress is None or isinstance(progress, bool) or callable(progress):
        return progress
    from .errors import SpecbasisError

    raise SpecbasisError(
        f"{name}: expected None (automatic), True, False or a callable "
        f"progress(name, done, total), got {progress!r}")


@contextlib.contextmanager
def shown(progress) -> Iterator[None]:
    """Around a library function with a ``progress=`` argument: its steps are shown or not.

    ``None``: on the display that is on (the command line's), else on a terminal once
    the call has taken :data:`AFTER` seconds; ``True``: always, from the start; ``False``:
    never (the enclosing steps still are); a callable: called as ``progress(name, done,
    total)`` on each step (module notes), and no line is shown.
    """
    if callable(progress) and not isinstance(progress, bool):
        with calling(progress):
            yield
        return
    if progress is False:
        frame = _push(Step("", kind="mute"))
        try:
            yield
        finally:
            _remove(_stack(), frame)
        return
    display = _DISPLAY
    if display is not None and (progress is None or display.enabled):
        yield
        return
    import sys

    with showing("always" if progress else "auto", sys.stderr, after=0.0 if progress else AFTER):
        yield


@contextlib.contextmanager
def showing(mode: str, stream=None, *, after: float | None = None) -> Iterator[None]:
    """Show this thread's steps on ``stream`` (default stderr) for the ``with`` block.

    Parameters
    ----------
    mode : {"auto", "always", "never"}
        ``"auto"``: when ``stream`` is a terminal; ``"always"``: also when it is a
        file or pipe (plain lines); ``"never"``: not at all — and no function inside
        shows its own (``progress=None`` defers to this).
    stream : file-like, optional
    after : float, optional
        Seconds before anything is shown (default :data:`AFTER`).
    """
    global _DISPLAY
    import sys

    stream = sys.stderr if stream is None else stream
    tty = _isatty(stream)
    enabled = mode == "always" or (mode == "auto" and tty)
    display = _Display(stream, enabled, tty, AFTER if after is None else after)
    with _LOCK:
        previous, _DISPLAY = _DISPLAY, display
    display.start()
    finished = False
    try:
        yield
        finished = True
    finally:
        display.close(finished)
        with _LOCK:
            # Stages left under way (a command's last) end with the display.
            del display.stack[display.depth:]
            _DISPLAY = previous


@contextlib.contextmanager
def paused() -> Iterator[None]:
    """Write to stdout or stderr in this block without sharing a line with the terminal line."""
    with _LOCK:
        display = _DISPLAY
        if display is not None:
            display.clear()
        yield


def _isatty(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError, OSError):
        return False


class _Display:
    """The stderr line of one thread's steps (see the module notes)."""

    def __init__(self, stream, enabled: bool, tty: bool, after: float):
        self.stream = stream
        self.enabled = enabled
        self.tty = tty
        self.after = after
        self.stack = _stack()
        self.depth = len(self.stack)  # the steps before it are not its own
        self.t0 = time.perf_counter()
        self.last = -math.inf
        self.width = 0  # characters of the terminal line now on screen
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        if self.enabled:
            self._thread = threading.Thread(target=self._beat, name="specbasis-progress",
                                            daemon=True)
            self._thread.start()

    def _beat(self) -> None:
        while not self._stop.wait(HEARTBEAT):
            self.refresh(heartbeat=True)

    def close(self, finished: bool = True) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        with _LOCK:
            top = next((k for k, s in enumerate(self.stack) if k >= self.depth
                        and s.kind not in ("frame", "mute")), None)
            if top is not None and finished:
                self.ended(self.stack, top)  # the last stage, if it took long
            self.clear()
            self.enabled = False

    def describe(self, now: float) -> str | None:
        visible = []
        for s in self.stack[self.depth:]:
            if s.kind == "mute":
                break
            if s.kind != "frame":
                visible.append(s)
        if not visible:
            return None
        extra = []
        took = now - visible[-1].t0
        if took >= 1.0:
            extra.append(f"{_duration(took)}")  # the heartbeat: grows while a step runs
        left = next((s.left(now) for s in visible if s.left(now)), None)
        if left:
            extra.append(left)
        text = ": ".join(s.text() for s in visible)
        return f"[{now - self.t0:5.1f} s] {text}" + (f" -- {', '.join(extra)}" if extra else "")

    def refresh(self, heartbeat: bool = False) -> None:
        if not self.enabled:
            return
        with _LOCK:
            if not heartbeat and _stack() is not self.stack:
                return  # a step of another thread: not this display's
            now = time.perf_counter()
            if now - self.t0 < self.after:
                return
            every = TTY_EVERY if self.tty else LINE_EVERY
            if heartbeat and self.tty:
                every = min(every, HEARTBEAT * 0.9)
            if now - self.last < every:
                return
            text = self.describe(now)
            if text is None:
                return
            self.write(text)
            self.last = now

    def write(self, text: str, keep: bool = False) -> None:
        """One line: on a terminal the line that is redrawn (``keep``: left on screen)."""
        try:
            if self.tty:
                width = max(20, shutil.get_terminal_size((100, 24)).columns - 1)
                if len(text) > width:  # a wrapped line cannot be redrawn: cut its middle
                    half = (width - 3) // 2
                    text = text[:half] + "..." + text[len(text) - (width - 3 - half):]
                pad = " " * max(0, self.width - len(text))
                self.stream.write("\r" + text + pad + ("\n" if keep else ""))
                self.width = 0 if keep else len(text)
            else:
                self.stream.write(text + "\n")
            self.stream.flush()
        except (OSError, ValueError):  # stderr closed or gone: progress is not worth an error
            self.enabled = False

    def clear(self) -> None:
        if self.tty and self.width:
            try:
                self.stream.write("\r" + " " * self.width + "\r")
                self.stream.flush()
            except (OSError, ValueError):
                self.enabled = False
            self.width = 0

    def ended(self, stack: list[Step], at: int) -> None:
        """Steps ``stack[at:]`` end: a top-level one that took long leaves a line."""
        if not self.enabled:
            return
        now = time.perf_counter()
        shown = [s for s in stack[self.depth: at + 1] if s.kind not in ("frame", "mute")]
        entry = stack[at]
        if (len(shown) != 1 or shown[0] is not entry or now - entry.t0 < self.after
                or now - self.t0 < self.after):
            return
        self.write(f"[{now - self.t0:5.1f} s] {entry.text()}: done in "
                   f"{_duration(now - entry.t0)}", keep=True)
        self.last = now
