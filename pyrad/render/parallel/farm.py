"""rpict's chunks of work done here (LocalFarm) or by forked worker processes (ProcessFarm).

Why processes: the tracer's Embree and numba kernels release the GIL and scale over threads,
but shading is numpy on arrays of a few thousand rays, run from Python one step at a time,
and that holds the GIL: profiled at -ab 0, one process keeps a little over one core busy
however many threads it has. Two processes, each tracing and shading its own chunks, keep
two.

The picture never depends on how many workers render it. The sampler's requests are cut into
chunks by their size alone (pyrad.render.chunks.chunk_bounds), numbered in the order the
sampler makes them, and chunk k is traced with random streams seeded from (seed, k): the pixel
jitter and the integrator's generator (specular and source sampling, ambient jitter); the
light sources' shadow-test statistics (-dc) start afresh with each chunk (tasks.py). A chunk
traced here and the same chunk traced by a worker give the same numbers.

With a shared ambient cache (-ab with -aa > 0) every value depends on the records made
before it, in one cache, which a worker's cache would not be: the cache stays in this process.
When the records' hemisphere rays cannot reach the cache themselves (-ab 1, no -aw; most of
such a render's time), the workers sample those hemispheres, and trace the pixels without
their ambient light, which this process adds (pyrad.render.ambient.new_records and
deferred.py say how that too stays independent of the workers).

How workers start (``start_farm``): forked, when this process has started no thread and
built no Embree scene (a command: rpict, the first render of a script), so that they share
the loaded scene without copying it; otherwise (a Jupyter kernel, whose threads are already
running; a second render in one process; rview's later passes) forking is not safe (Embree's
TBB and any running thread do not survive fork()), and they are started afresh with
forkserver (spawn where there is none): the scene and the options are passed to them
explicitly (tasks.WorkerStart), each builds its integrator as this process built its own,
and the picture is the same either way.

When everything stays in this process:
  * a shared ambient cache whose records' hemispheres use it too (-ab 2 and more, or -aw);
  * a small picture (fewer than ``MIN_PARALLEL_PIXELS`` pixels, or with ambient bounces
    ``MIN_PARALLEL_AMBIENT_PIXELS``): starting workers costs more;
  * PYRAD_PROCESSES=1 (the variable sets the number of workers; default: the CPUs this
    process may use, at most MAX_WORKERS).
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import pickle
import signal
import sys
import threading
import traceback
from collections import deque
from typing import Callable

import numpy as np

from pyrad.diagnostics import warn
from pyrad.errors import PyradError, UsageError
from pyrad.render.ambient.new_records import hemispheres_leave_cache_alone
from pyrad.render.chunks import chunk_bounds
from pyrad.render.parallel.deferred import shares_ambient_cache
from pyrad.render.parallel.tasks import PIXELS, ChunkTracer
from pyrad.render.parent_watch import die_with_parent
from pyrad.render.progress import NULL_METER
# Chunks sent to a worker at a time. One: a second one sent while the worker is sending its
# answer would fill both directions of the pipe and block both processes.
IN_FLIGHT = 1
MAX_WORKERS = 8
MIN_PARALLEL_PIXELS = 1 << 15
# With ambient bounces a pixel costs hundreds of rays: workers pay for themselves sooner
# (IBL 128x85 -ab 1: 6.6-7.5 s in one process, 3.8-4.9 s with two).
MIN_PARALLEL_AMBIENT_PIXELS = 1 << 12
WORKERS_VARIABLE = "PYRAD_PROCESSES"
WORKER_DIED = "a pyrad worker process died (out of memory, or killed)"


def worker_count() -> int:
    """PYRAD_PROCESSES, or the CPUs this process may run on (at most MAX_WORKERS)."""
    text = os.environ.get(WORKERS_VARIABLE, "").strip()
    if text:
        try:
            count = int(text)
        except ValueError:
            count = 0
        if count < 1:
            raise UsageError(f"{WORKERS_VARIABLE}={text!r}: expected a whole number >= 1")
        return count
    try:
        cpus = len(os.sched_getaffinity(0))
    except AttributeError:          # not Linux
        cpus = os.cpu_count() or 1
    return max(1, min(cpus, MAX_WORKERS))


class _Ticket:
    """One request: the numbered tasks it was cut into, answered in that order."""

    def __init__(self, kind: str, tasks: list[tuple[int, object]]):
        self.kind, self.tasks = kind, tasks

    @property
    def keys(self) -> list[tuple[str, int]]:
        return [(self.kind, index) for index, _ in self.tasks]


class LocalFarm:
    """The tasks done here, in order, when they are collected."""

    workers = 1
    meter = NULL_METER      # progress (pyrad.render.progress): set by the render that reports

    def __init__(self, jobs: ChunkTracer):
        self.jobs = jobs
        self.next_chunk = 0

    def submit(self, x: np.ndarray, y: np.ndarray) -> _Ticket:
        """Pixel samples at (x, y), cut into chunks numbered in the order they come."""
        bounds = chunk_bounds(len(x))
        tasks = [(self.next_chunk + k, (x[a:b], y[a:b]))
                 for k, (a, b) in enumerate(zip(bounds[:-1], bounds[1:]))]
        self.next_chunk += len(tasks)
        return self.submit_tasks(PIXELS, tasks)

    def submit_tasks(self, kind: str, tasks: list[tuple[int, object]]) -> _Ticket:
        """Tasks (index, arguments) of one kind, numbered by the caller."""
        return _Ticket(kind, tasks)

    def collect_tasks(self, ticket: _Ticket) -> list[tuple]:
        answers = []
        with self.meter.phase(len(ticket.tasks)) as phase:
            for index, args in ticket.tasks:
                answers.append(self.jobs.run(ticket.kind, index, args)[0])
                phase.done += 1
                self.meter.tick()
        return answers

    def collect(self, ticket: _Ticket) -> tuple[np.ndarray, np.ndarray]:
        return _join(self.collect_tasks(ticket))

    def __call__(self, x, y):
        return self.collect(self.submit(x, y))

    def close(self) -> None:
        pass


class ProcessFarm(LocalFarm):
    """The chunks traced by worker processes, each with its own Embree scene and integrator:
    forked (``method`` "fork"), built from the scene this process had loaded (shared, not
    copied), or started afresh ("forkserver", "spawn"), built by ``make_chunk_tracer`` (a
    picklable tasks.WorkerStart) from the scene and options it carries."""

    def __init__(self, make_chunk_tracer: Callable[[], ChunkTracer], workers: int,
                 method: str = "fork"):
        self.method = method
        self.tasks_done = 0             # tasks the workers answered (a sign they worked)
        self.next_chunk = 0
        self.rays = 0                   # rays the workers traced (for -t reports)
        self.user = self.system = 0.0   # their processor seconds (for -t reports)
        self.todo: deque = deque()
        self.done: dict[tuple[str, int], tuple] = {}
        self.busy: dict = {}
        self.processes = []
        sys.stdout.flush()              # a child must not inherit unwritten output
        sys.stderr.flush()
        context = _context(method)
        forked = method == "fork"
        with _main_module_not_rerun(forked):
            self._start(context, workers, make_chunk_tracer, forked)
        self.workers = workers

    def _start(self, context, workers: int, make_chunk_tracer, forked: bool) -> None:
        for _ in range(workers):
            ours, theirs = context.Pipe()
            # a forked worker inherits the parent's ends of earlier workers' pipes; a worker
            # started afresh has only what it is given
            others = list(self.busy) if forked else []
            process = context.Process(target=_worker_main, name="pyrad-worker", daemon=True,
                                      args=(theirs, others, make_chunk_tracer, forked))
            process.start()
            theirs.close()
            self.busy[ours] = 0
            self.processes.append(process)

    def submit_tasks(self, kind: str, tasks: list[tuple[int, object]]) -> _Ticket:
        ticket = _Ticket(kind, tasks)
        self.todo.extend((kind, index, args) for index, args in tasks)
        self._send()
        return ticket

    def collect_tasks(self, ticket: _Ticket) -> list[tuple]:
        wanted = ticket.keys
        with self.meter.phase(len(wanted)) as phase:
            while True:
                phase.done = sum(key in self.done for key in wanted)
                if phase.done == len(wanted):
                    break
                self._receive()
                self.meter.tick()
        return [self.done.pop(key) for key in wanted]

    def _send(self) -> None:
        while self.todo:
            connection = min(self.busy, key=self.busy.get)
            if self.busy[connection] >= IN_FLIGHT:
                return
            try:
                connection.send(self.todo.popleft())
            except OSError:             # the worker is gone: its last words, if any, say why
                _raise_gone(connection)
            self.busy[connection] += 1

    def _receive(self) -> None:
        """The answers that come before the next progress report is due (perhaps none)."""
        waiting = [c for c, n in self.busy.items() if n]
        if not waiting:
            raise PyradError("internal error: waiting for tasks no worker is doing")
        # here, not at the top: multiprocessing.connection (socket, tempfile) costs every
        # render ~20 ms of start-up, and only one with workers needs it
        from multiprocessing.connection import wait
        for connection in wait(waiting, timeout=self.meter.timeout()):
            try:
                message = connection.recv()
            except EOFError:
                raise PyradError(WORKER_DIED) from None
            if message[0] == "error":
                _raise_worker_error(*message[1:])
            _, key, answer, rays, user, system = message
            self.done[key] = answer
            self.tasks_done += 1
            self.rays += rays
            self.user += user
            self.system += system
            self.busy[connection] -= 1
        self._send()

    def close(self) -> None:
        """Stop the workers: idle ones are told to, busy ones (the render was interrupted or
        failed, their answers are not wanted) are terminated."""
        for (connection, busy), process in zip(self.busy.items(), self.processes):
            if busy:
                process.terminate()
                continue
            try:
                connection.send(None)
            except OSError:
                process.terminate()
        for process in self.processes:
            process.join(timeout=5)
            if process.is_alive():
                process.kill()
                process.join()
        for connection in self.busy:
            connection.close()
        self.busy = {}
        self.processes = []


def _join(parts) -> tuple[np.ndarray, np.ndarray]:
    if len(parts) == 1:
        return parts[0][0], parts[0][1]
    return (np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]))


def _raise_gone(connection):
    """A worker's pipe is broken: its error report if it sent one before it went, else the
    news that it died."""
    try:
        message = connection.recv() if connection.poll() else None
    except (EOFError, OSError):
        message = None
    if message is not None and message[0] == "error":
        _raise_worker_error(*message[1:])
    raise PyradError(WORKER_DIED)


def _raise_worker_error(error, text: str):
    if isinstance(error, PyradError):
        raise error
    raise PyradError(f"a pyrad worker process failed:\n{text}")


def _worker_main(connection, others, make_chunk_tracer, forked: bool = True) -> None:
    """A worker: build the integrator, then do the tasks it is sent until told to stop
    (None) or until this process's parent is gone (end of file, or killed with it)."""
    die_with_parent(forked)
    for other in others:               # the parent's ends of earlier workers' pipes
        other.close()
    # Ctrl-C reaches the whole process group: the parent decides what stops; a TERM or
    # HUP sent to the parent's handlers here would raise its interrupt in a worker.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for name in ("SIGTERM", "SIGHUP"):
        if hasattr(signal, name):
            signal.signal(getattr(signal, name), signal.SIG_DFL)
    try:
        jobs = make_chunk_tracer()
        while True:
            try:
                task = connection.recv()
            except EOFError:
                return
            if task is None:
                return
            kind, index, args = task
            before = os.times()
            answer, rays = jobs.run(kind, index, args)
            after = os.times()
            connection.send(("done", (kind, index), answer, rays, after.user - before.user,
                             after.system - before.system))
    except BaseException as exc:       # every failure goes to the parent, which reports it
        _send_error(connection, exc)


def _send_error(connection, exc: BaseException) -> None:
    text = "".join(traceback.format_exception(exc))
    try:
        connection.send(("error", exc, text))
    except Exception:                  # an exception that does not pickle
        connection.send(("error", PyradError(str(exc)) if isinstance(exc, PyradError)
                         else None, text))


# ---------------------------------------------------------------------------------------------
# Workers started afresh: forkserver where there is one (a server process started once, from
# which each worker is forked with pyrad already imported), else spawn.
FRESH_METHOD = ("forkserver" if "forkserver" in multiprocessing.get_all_start_methods()
                else "spawn")
# A worker started afresh builds its integrator and Embree scene itself (about 2 s on a loaded
# 2-core machine; a forked one shares the parent's): only larger pictures pay for that.
FRESH_START_FACTOR = 4
# what the server imports once for all its workers: the renderer and its numba kernels
PRELOAD = ["pyrad.render.parallel.tasks", "pyrad.render.integrator", "pyrad.render.trace_kernels",
           "pyrad.render.ambient.sampling_kernels", "pyrad.render.ambient.cache_kernels",
           "pyrad.geometry.quadric_numba", "pyrad.patterns.picture_kernels"]
# The farm of the latest render that had workers: (method, workers, tasks they answered),
# for whoever wants to know that a render used them (tests, benchmarks).
last_farm: dict[str, object] = {}


@contextlib.contextmanager
def _main_module_not_rerun(forked: bool):
    """While workers start afresh: multiprocessing would have each one run the parent's main
    script again (spawn's "safe importing of main module"), so a script that renders twice
    without an ``if __name__ == "__main__":`` guard would render again in every worker, and
    fail. A worker needs nothing from the main script (WorkerStart is pyrad's own), so the
    main script is left out of what the workers are told to prepare."""
    if forked:
        yield
        return
    from multiprocessing import spawn
    original = spawn.get_preparation_data

    def without_main(name):
        data = original(name)
        data.pop("init_main_from_path", None)
        data.pop("init_main_from_name", None)
        return data
    spawn.get_preparation_data = without_main
    try:
        yield
    finally:
        spawn.get_preparation_data = original


def _context(method: str):
    context = multiprocessing.get_context(method)
    if method == "forkserver":
        context.set_forkserver_preload(PRELOAD)     # workers start with pyrad imported
    return context


def fork_is_safe() -> bool:
    """No thread started and no Embree scene built in this process yet."""
    from pyrad.render import trace
    return threading.active_count() == 1 and not trace.embree_started()


def start_farm(make_chunk_tracer: Callable[[], ChunkTracer], params, pixels: int,
               prepare: Callable[[], None] = lambda: None,
               fresh_start: Callable[[], ChunkTracer] | None = None) -> LocalFarm | None:
    """Worker processes for a picture of ``pixels`` pixels, or None when it is rendered in
    this process (see the module text for when). Forked from this process when that is safe
    (``prepare()`` runs first, loading what they would each load otherwise; it runs too for
    a picture rendered here that is as large as one workers would share), else started
    afresh with ``fresh_start`` (a picklable tasks.WorkerStart), which builds each worker's
    integrator itself."""
    workers = worker_count()
    shared = shares_ambient_cache(params)
    smallest = (MIN_PARALLEL_AMBIENT_PIXELS if params.ambient_bounces > 0
                else MIN_PARALLEL_PIXELS)
    if (workers < 2 or pixels < smallest
            or (shared and not hemispheres_leave_cache_alone(params))):
        if pixels >= smallest:
            # rendered here, and large enough to load the compiled kernels anyway: now,
            # rather than after its first hundred thousand rays were traced in numpy
            prepare()
        return None
    if fork_is_safe():
        prepare()
        if fork_is_safe():
            return _started(ProcessFarm(make_chunk_tracer, workers))
    if fresh_start is None or pixels < FRESH_START_FACTOR * smallest:
        return None
    try:
        pickle.dumps(fresh_start)
    except Exception as exc:            # what a worker started afresh must be handed
        warn(f"rendering in one process: worker processes cannot be started afresh here "
             f"(fork is not safe after threads or Embree) and the scene cannot be handed "
             f"to them ({type(exc).__name__}: {exc})")
        return None
    return _started(ProcessFarm(fresh_start, workers, FRESH_METHOD))


def _started(farm: ProcessFarm) -> ProcessFarm:
    last_farm.clear()
    last_farm.update(method=farm.method, workers=farm.workers, farm=farm)
    return farm
