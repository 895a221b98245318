"""How far a render is, told while it works: rpict's -t reports, the terminal bar, the API's
``progress=`` callback.

A picture is done in large phases (a band of scanlines; in it the sampler's requests; in a
request the pixel chunks and then, with the irradiance cache, rounds of new records whose
hemispheres are sampled in chunks), and a 400x400 image-based render spends tens of seconds
in one band. Finished scanlines alone would say nothing for that long. So each phase opens a
``Meter.phase`` while it works and sets how much of it is done as its pieces finish (a chunk
answered, a round of records stored), and the work polls the meter (``tick``) between pieces:
the integrator once per traced batch, the worker farm whenever it waits (it waits no longer
than the next report is due). A tick is a clock read unless something is due.

Phases nest: a phase stands for ``weight`` units of its parent (by default what is left of
the parent), so the picture's fraction is the finished scanlines plus the current band's
share, plus the current request's share of that, and so on. It is an estimate between
finished scanlines (the pieces differ in cost), kept from going backward; at a finished
block it is Radiance's own (scanlines done / scanlines).

Nothing here changes what is traced or in which order: the meter only reads counters and the
clock, so a picture is the same with or without reports.
"""

from __future__ import annotations

import contextlib
import os
import socket
import sys
import time
from dataclasses import dataclass
from typing import Callable, Iterator, TextIO

BAR_SECONDS = 0.5          # the terminal bar is redrawn this often
CALLBACK_SECONDS = 1.0     # the API's progress callback, when no t= is given
BAR_WIDTH = 30
CLOCK = time.monotonic     # the meters' clock (a test may put a fake one here)


def _now() -> float:
    return CLOCK()


class Phase:
    """One phase of work: ``done`` of ``total`` units; it stands for ``weight`` units of the
    phase it is inside."""

    __slots__ = ("total", "done", "weight")

    def __init__(self, total: float, weight: float | None = None):
        self.total = max(float(total), 1e-300)
        self.done = 0.0
        self.weight = weight


class NullMeter:
    """No reports: every call does nothing (the default of a render context, and a worker
    process's meter: only the process that owns the picture reports)."""

    active = False

    def tick(self) -> None:
        pass

    def timeout(self) -> float | None:
        return None

    @contextlib.contextmanager
    def phase(self, total: float, weight: float | None = None) -> Iterator[Phase]:
        """A phase of ``total`` units, open while the block runs (see Meter)."""
        phase = self.open(total, weight)
        try:
            yield phase
        finally:
            self.close(phase)

    def open(self, total: float, weight: float | None = None) -> Phase:
        return Phase(total, weight)

    def close(self, phase: Phase) -> None:
        pass


NULL_METER = NullMeter()


class Meter(NullMeter):
    """Phases of work and a clock: ``on_due()`` is called from ``tick`` every ``interval``
    seconds of ``clock`` (at the first tick after it is due)."""

    active = True

    def __init__(self, interval: float, on_due: Callable[[], None],
                 clock: Callable[[], float] = _now):
        self.interval = float(interval)
        self.on_due = on_due
        self.clock = clock
        self.due = clock() + self.interval
        self.stack: list[Phase] = []

    def tick(self) -> None:
        now = self.clock()
        if now >= self.due:
            self.due = now + self.interval
            self.on_due()

    def timeout(self) -> float:
        """Seconds until the next tick is due (how long a wait may block)."""
        return max(0.0, self.due - self.clock())

    def open(self, total: float, weight: float | None = None) -> Phase:
        phase = Phase(total, weight)
        self.stack.append(phase)
        return phase

    def close(self, phase: Phase) -> None:
        if phase in self.stack:
            self.stack.remove(phase)

    def fraction(self) -> float:
        """The outermost phase's done share, inner phases counted at their weight."""
        inner = 0.0
        for index in range(len(self.stack) - 1, -1, -1):
            phase = self.stack[index]
            share = 0.0
            if index + 1 < len(self.stack):
                child = self.stack[index + 1]
                weight = child.weight if child.weight is not None else \
                    max(phase.total - phase.done, 0.0)
                share = weight * inner
            inner = min(1.0, max(0.0, (phase.done + share) / phase.total))
        return inner


@dataclass
class ProgressReport:
    """What a ``progress=`` callback is given: the share done (0 to 1), rays traced (this
    process and its workers), seconds since the render started, and scanlines finished of
    the picture's scanlines."""

    fraction: float
    rays: int
    elapsed: float
    rows_done: int
    rows: int


class RenderProgress:
    """A render's reports: Radiance's -t lines every ``interval`` seconds on ``stream``, a
    bar with rate and time left on it when it is a terminal (``bar``), and ``callback`` every
    ``callback_interval`` seconds. ``counts()`` gives (rays, user s, system s) so far."""

    def __init__(self, rows: int, counts: Callable[[], tuple[int, float, float]], *,
                 interval: float = 0, bar: bool = False, callback=None,
                 callback_interval: float | None = None, stream: TextIO | None = None,
                 program: str = "rpict", clock: Callable[[], float] = _now,
                 wall: Callable[[], float] = time.time, started: float | None = None):
        self.rows, self.counts = rows, counts
        self.interval, self.bar, self.callback = interval, bar, callback
        self.callback_interval = callback_interval or interval or CALLBACK_SECONDS
        self.stream = stream
        self.program = program
        self.clock, self.wall = clock, wall
        self.started_wall = wall() if started is None else started
        self.started = clock() - (wall() - self.started_wall)
        self.rows_done = 0
        self.best = 0.0                  # the fraction last told (never goes back)
        self.last_report = self.last_callback = self.last_bar = self.clock()
        self.bar_shown = False
        self.asked = False
        periods = [p for p, on in ((interval, interval > 0), (BAR_SECONDS, bar),
                                   (self.callback_interval, callback is not None)) if on]
        self.meter = (Meter(min(periods), self.poll, clock) if periods else NULL_METER)
        self._root: Phase | None = None          # the picture's phase, in scanlines

    # ----- the render's side ------------------------------------------------------------------
    def start(self, rows_done: int) -> None:
        """Before the first scanline (``rows_done`` recovered ones); a first -t line."""
        if self.meter.active:
            self._root = self.meter.open(max(self.rows, 1))
        self.update(rows_done)
        if self.interval > 0:
            self._report()

    def update(self, rows_done: int) -> None:
        """Scanlines finished so far (a block is written)."""
        self.rows_done = rows_done
        if self._root is not None:
            self._root.done = rows_done
        self.meter.tick()

    def finish(self) -> None:
        """The picture is complete: the last -t line, the bar cleared, the callback at 1."""
        self.rows_done = self.rows
        self.best = 1.0
        self._close_root()
        self.clear()
        if self.interval > 0:
            self._report()
        if self.callback is not None:
            self.callback(self.report())

    def clear(self) -> None:
        """The bar taken off the terminal (before a message)."""
        if self.bar_shown and self.stream is not None:
            self.stream.write("\r" + " " * 79 + "\r")
            self.stream.flush()
            self.bar_shown = False

    def stop(self) -> None:
        """The render ended early (interrupted, failed)."""
        self._close_root()
        self.clear()

    def _close_root(self) -> None:
        if self._root is not None:
            self.meter.close(self._root)
            self._root = None

    # ----- what is told -----------------------------------------------------------------------
    def fraction(self) -> float:
        if self._root is not None:
            value = self.meter.fraction()
        else:
            value = self.rows_done / self.rows if self.rows else 1.0
        self.best = max(self.best, min(value, 1.0))
        return self.best

    def report(self) -> ProgressReport:
        rays = self.counts()[0]
        return ProgressReport(self.fraction(), rays, self.clock() - self.started,
                              self.rows_done, self.rows)

    def report_soon(self) -> None:
        """A -t line at the next tick, whenever the last one was (rpict's SIGCONT)."""
        if self.meter.active:
            self.asked = True
            self.meter.due = float("-inf")

    def poll(self) -> None:
        """Called by the meter: whatever is due now."""
        now = self.clock()
        slack = 1e-9
        if self.asked or (self.interval > 0 and now + slack >= self.last_report + self.interval):
            self.asked = False
            self._report()
        if self.callback is not None and \
                now + slack >= self.last_callback + self.callback_interval:
            self.last_callback = now
            self.callback(self.report())
        if self.bar and now + slack >= self.last_bar + BAR_SECONDS:
            self._draw_bar()
        self._schedule()

    def _schedule(self) -> None:
        """The meter's next tick: when the first of the reports is due."""
        if not self.meter.active or self.asked:
            return
        due = [self.last_report + self.interval if self.interval > 0 else None,
               self.last_callback + self.callback_interval if self.callback else None,
               self.last_bar + BAR_SECONDS if self.bar else None]
        self.meter.due = min(d for d in due if d is not None)

    def _report(self) -> None:
        """Radiance's report line (rpict.c report()): rays, percent done, user, system and
        real hours, host and process id."""
        self.last_report = self.clock()
        rays, user, system = self.counts()
        hours = 1.0 / 3600.0
        real = self.wall() - self.started_wall
        line = (f"{rays} rays, {100.0 * self.fraction():4.2f}% after {user * hours:.3f}u "
                f"{system * hours:.3f}s {real * hours:.3f}r hours on {socket.gethostname()} "
                f"(PID {os.getpid()})")
        if self.stream is not None:
            shown = self.bar_shown
            self.clear()
            print(f"pyrad {self.program}: {line}", file=self.stream, flush=True)
            if shown:
                self._draw_bar()
        self._schedule()

    def _draw_bar(self) -> None:
        self.last_bar = self.clock()
        if self.stream is None:
            return
        self.stream.write("\r" + bar_text(self.program, self.fraction(), self.counts()[0],
                                          self.clock() - self.started))
        self.stream.flush()
        self.bar_shown = True


def bar_text(program: str, fraction: float, rays: int, elapsed: float) -> str:
    """``rpict  45.2% [#############.................] 6.8M rays 340k/s 0:20<0:24``: the
    share done, rays traced and their rate, time so far and time left (estimated from the
    share done so far)."""
    filled = int(fraction * BAR_WIDTH)
    rate = rays / elapsed if elapsed > 0 else 0.0
    left = elapsed * (1.0 - fraction) / fraction if fraction > 0 else None
    return (f"{program} {100.0 * fraction:5.1f}% [{'#' * filled}{'.' * (BAR_WIDTH - filled)}] "
            f"{_count(rays)} rays {_count(rate)}/s {_clock(elapsed)}<"
            f"{_clock(left) if left is not None else '?'}")


def _count(value: float) -> str:
    for limit, suffix in ((1e9, "G"), (1e6, "M"), (1e3, "k")):
        if value >= limit:
            return f"{value / limit:.1f}{suffix}"
    return f"{value:.0f}"


def _clock(seconds: float) -> str:
    seconds = int(round(seconds))
    hours, rest = divmod(seconds, 3600)
    minutes, seconds = divmod(rest, 60)
    return f"{hours}:{minutes:02d}:{seconds:02d}" if hours else f"{minutes}:{seconds:02d}"


def attach_meter(meter, ctx, farm=None) -> None:
    """The render's integrator and worker farm tell ``meter`` how far they are."""
    ctx.meter = meter
    if farm is not None:
        farm.meter = meter


def process_counts(ctx, farm) -> Callable[[], tuple[int, float, float]]:
    """(rays, user seconds, system seconds) of this process and its workers so far."""
    def counts():
        times = os.times()
        rays, user, system = ctx.ray_count, times.user, times.system
        if farm is not None and hasattr(farm, "rays"):
            rays, user, system = (rays + farm.rays, user + farm.user, system + farm.system)
        return rays, user, system
    return counts


def stderr_is_terminal() -> bool:
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False
