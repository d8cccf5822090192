"""Local worker processes for sweeps, started as ``python -m edt_exudyn.apps.workers PARENT_PID``.

Why not multiprocessing: its spawned workers import the caller's main module again, so a
plain script that calls ``edt.sweep`` without an ``if __name__ == "__main__"`` guard starts
the sweep once more inside every worker, and each dies. These workers are a fresh interpreter
running this module: nothing of the caller's script or notebook is imported, with or without
a guard.

The protocol: the parent writes a job frame, the arguments of sweep_point.run_point, on the
worker's stdin; the worker answers with one frame holding the row it returns. A frame is an 8-byte little-endian length, then a pickle. The worker answers
on a copy of its stdout and points fd 1 at stderr, so a print in a run cannot corrupt a frame.
A worker that ends without answering (killed, out of memory, a crash) is reported as dead for
the job it held (:func:`run_jobs`); the next job gets a new worker.
"""
from __future__ import annotations

import os
import pickle
import queue
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

WATCH_PERIOD_S = 0.25
_HEADER = struct.Struct("<Q")
_SLOT_DONE = object()


def read_frame(stream):
    """The next object on ``stream``, or None at its end (the other side closed or died)."""
    head = stream.read(_HEADER.size)
    if len(head) < _HEADER.size:
        return None
    (size,) = _HEADER.unpack(head)
    data = stream.read(size)
    return pickle.loads(data) if len(data) == size else None


def write_frame(stream, obj):
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(_HEADER.pack(len(data)) + data)
    stream.flush()


def watch_parent(parent_pid):
    """Exit when the parent has died (checked every WATCH_PERIOD_S, in a daemon thread)."""
    def watch():
        while True:
            time.sleep(WATCH_PERIOD_S)
            if os.getppid() != parent_pid:
                os._exit(3)
    threading.Thread(target=watch, daemon=True).start()


def main(argv=None) -> int:
    """The worker's loop: answer every job frame on stdin until it closes."""
    import signal
    argv = sys.argv[1:] if argv is None else argv
    answers = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)                                    # prints of a run go to stderr, not into a frame
    sys.stdout = sys.stderr
    signal.signal(signal.SIGINT, signal.SIG_IGN)     # the parent decides about Ctrl-C (it ends us)
    watch_parent(int(argv[0]))
    from edt_exudyn.apps.sweep_point import run_point
    jobs = sys.stdin.buffer
    while (job := read_frame(jobs)) is not None:
        write_frame(answers, run_point(*job))
    return 0


def _start_worker() -> subprocess.Popen:
    env = dict(os.environ)
    # the package as this process imported it, even when it is not installed (a source tree)
    root = str(Path(__file__).resolve().parents[2])   # above edt_exudyn/apps/workers.py
    env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH")) if p)
    return subprocess.Popen([sys.executable, "-m", "edt_exudyn.apps.workers", str(os.getpid())], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, env=env)


def _serve(slot_jobs, answers, stop, live):
    """One worker slot: run jobs from ``slot_jobs`` on a worker, a new one after a death."""
    proc = None
    try:
        while not stop:
            try:
                args = slot_jobs.get_nowait()
            except queue.Empty:
                return
            if proc is None:
                proc = _start_worker()
                live.append(proc)
            try:
                write_frame(proc.stdin, args)
                result = read_frame(proc.stdout)
            except OSError:                    # a broken pipe: the worker is gone
                result = None
            if result is None:
                answers.put((args, None, f"worker process died (exit code {proc.wait()})"))
                proc = None
            else:
                answers.put((args, result, None))
    finally:
        if proc is not None:
            try:
                if proc.stdin is not None:
                    proc.stdin.close()         # the worker's end: its loop returns
            except OSError:
                pass
            proc.wait()
        answers.put(_SLOT_DONE)


def run_jobs(jobs, workers: int, stop):
    """Run ``sweep_point.run_point(*args)`` for each ``args`` in ``jobs`` on ``workers`` worker processes;
    yields ``(args, result, None)`` or ``(args, None, why)`` for a worker that died, as each
    ends. ``stop`` (interrupt.stop_requests): once true, the workers are killed and nothing
    more is yielded (their jobs did not end)."""
    todo: queue.Queue = queue.Queue()
    for args in jobs:
        todo.put(args)
    answers: queue.Queue = queue.Queue()
    live: list = []
    slots = [threading.Thread(target=_serve, args=(todo, answers, stop, live), daemon=True)
             for _ in range(max(1, min(workers, todo.qsize())))]
    for t in slots:
        t.start()
    running = len(slots)
    try:
        while running and not stop:
            try:
                item = answers.get(timeout=WATCH_PERIOD_S)
            except queue.Empty:
                continue
            if item is _SLOT_DONE:
                running -= 1
            elif not stop:
                yield item
    finally:
        for proc in list(live):
            if proc.poll() is None and (stop or running):
                proc.kill()
        for t in slots:
            t.join(timeout=10.0)


if __name__ == "__main__":
    sys.exit(main())
