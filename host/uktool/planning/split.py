"""A long cruise integrated as two halves at once, the second from the exact on-path state.

At a constant speed v on a conic, figure-eight or line, a diff_drive robot that is on its
constraints stays on them, so its state at any later time is known in closed form up to
quadratures along the path: s where the arc length from the start reaches v·Δt, the heading
turned by the path's tangent, each wheel's angle advanced by (arc ± l/2·turn)/r and the rates
of the constraints. The cruise [t0, t1] of such a mission is cut at its middle: the second half
starts from that predicted state and runs in a forked worker while this process integrates the
first half from the state it has. When the first half ends within SPLIT_MATCH of the prediction
(it does whenever the integration holds its tolerances) the two are kept; otherwise the second
half is integrated again from where the first one ended, as without the cut.

The cut depends on the mission alone (never on the cores), so a plan is the same on every
machine: without a worker (one core, no fork, another thread running) the halves run here one
after the other.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import pickle
import shutil
import signal
import tempfile
import threading
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from uktool import progress
from uktool.planning.dynamics import cases, paths
from uktool.planning.dynamics.integrate import Solution, dop853_chunks

SPLIT_MIN_S = 600.0  # a cruise at least this long is cut in two (10 min: the worker pays off)
SPLIT_MATCH = 1e-8  # largest |first half's end - prediction| per state component to keep both
ON_PATH = 1e-9  # largest constraint residual at the cruise's start for the prediction to hold
PANELS = 512  # Gauss–Legendre panels per path span (16 nodes each): quadratures to round-off
NODES = 16


# The cut time of a cruise piece [t0, t1] that starts from state y, or None when it is not cut:
# a diff_drive mission on a conic, figure-eight or line at a constant speed over a piece of at
# least SPLIT_MIN_S, starting on its constraints.
def split_time(case: cases.Case, t0: float, t1: float, y: np.ndarray) -> float | None:
    if case.model != "diff_drive" or t1 - t0 < SPLIT_MIN_S or case.law is None:
        return None
    if not isinstance(case.path, paths.Conic | paths.Gerono | paths.Line):
        return None
    mid = 0.5 * (t0 + t1)
    if any(case.law.at(t)[1] != 0.0 for t in (t0, mid, t1)):
        return None
    n = case.n
    q, qd = y[None, :n], y[None, n:]
    u = case.inputs_v(np.array([t0]), q)
    res = np.array(case.module.residuals_v(q, qd, u, case.params), dtype=float)
    if not np.nanmax(np.abs(res)) <= ON_PATH:
        return None
    return mid


# The cruise [t0, t1] from y cut at tm (see the module's docstring), as consecutive chunks of
# about `span` seconds (dop853_chunks): the first half's come as they are integrated while a
# forked worker integrates the second half from the predicted state and spills its chunks to
# files, read back one at a time once the first half has ended at the prediction (without a
# worker, or past it, the second half is integrated here). Memory: one chunk at a time, whatever
# the cruise's length.
def halves_chunks(
    rhs: Callable,
    case: cases.Case,
    times: tuple[float, float, float],
    y: np.ndarray,
    tols: tuple[float, float, float],
    span: float,
) -> Iterator[Solution]:
    t0, tm, t1 = times
    assert case.law is not None  # split_time cuts only a diff_drive cruise
    speed = case.law.at(t0)[0]
    predicted = on_path_state(case, y, speed * (tm - t0), speed)
    worker = (
        _Spiller(lambda: dop853_chunks(rhs, tm, predicted, t1, *tols, span=span))
        if _can_fork()
        else None
    )
    try:
        end = y
        for sol in dop853_chunks(rhs, t0, y, tm, *tols, span=span):
            end = sol.y_end
            yield sol
        on_prediction = np.abs(end - predicted).max() <= SPLIT_MATCH
        if worker is not None and on_prediction:
            yield from worker.results()
        else:
            start = predicted if on_prediction else end
            yield from dop853_chunks(rhs, tm, start, t1, *tols, span=span)
    finally:
        if worker is not None:
            worker.close()


class _Spiller:
    """A forked worker that runs a generator of Solutions and pickles each to its own file."""

    # Fork the worker running `chunks()` (its files in a new temporary directory).
    def __init__(self, chunks: Callable[[], Iterator[Solution]]) -> None:
        self.chunks = chunks
        self.folder = Path(tempfile.mkdtemp(prefix="uktool-plan-"))
        context = multiprocessing.get_context("fork")
        self.receive, send = context.Pipe(duplex=False)
        self.process = context.Process(target=self._work, args=(chunks, send), daemon=True)
        self.process.start()
        send.close()

    # In the worker: each chunk to the next numbered file, then ("ok", count) or ("error", why).
    def _work(self, chunks: Callable[[], Iterator[Solution]], send) -> None:
        progress.install(None)  # the parent reports the progress
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's: it ends this one
        try:
            count = 0
            for sol in chunks():
                with (self.folder / f"{count:06d}.pkl").open("wb") as out:
                    pickle.dump(sol, out, protocol=pickle.HIGHEST_PROTOCOL)
                count += 1
            send.send(("ok", count))
        except FloatingPointError as exc:  # a step-size underflow: raised again in the parent
            send.send(("error", str(exc)))
        finally:
            send.close()

    # The worker's chunks in order, each read (and its file removed) when it is asked for.
    def results(self) -> Iterator[Solution]:
        try:
            kind, value = self.receive.recv()
        except EOFError:  # the worker died (any other error): its half runs here
            yield from self.chunks()
            return
        if kind == "error":
            raise FloatingPointError(value)
        for k in range(value):
            path = self.folder / f"{k:06d}.pkl"
            with path.open("rb") as src:
                sol = pickle.load(src)
            path.unlink()
            yield sol

    # End the worker if it still runs and remove its files.
    def close(self) -> None:
        self.receive.close()
        if self.process.is_alive():
            self.process.terminate()
        self.process.join()
        shutil.rmtree(self.folder, ignore_errors=True)


# Whether a worker may be forked: a fork start method, no other thread (a fork copies only the
# calling one), and a second core to run it on.
def _can_fork() -> bool:
    if "fork" not in multiprocessing.get_all_start_methods() or threading.active_count() > 1:
        return False
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return (cores or 1) >= 2


# The state on the constraints `distance` metres of path further on from y (which is on them),
# at the speed `speed`: s by arc length, heading by the tangent's turn, wheel angles by
# (distance ± l/2·turn)/r, and the rates the constraints give at that s and speed.
def on_path_state(case: cases.Case, y: np.ndarray, distance: float, speed: float) -> np.ndarray:
    path, (r, ell) = case.path, case.params[3:5]
    s0 = float(y[5])
    s = _s_after(path, s0, distance)
    turn = _integral(path, s0, s, _turn_rate)
    d = path.derivs(s)
    px, px1, px2, py, py1, py2 = d[0], d[1], d[2], d[5], d[6], d[7]
    sd = speed / math.hypot(px1, py1)
    phid = (px1 * py2 - py1 * px2) / (px1**2 + py1**2) * sd
    half = ell / 2
    return np.array(
        [
            px,
            py,
            y[2] + turn,
            y[3] + (distance + half * turn) / r,
            y[4] + (distance - half * turn) / r,
            s,
            px1 * sd,
            py1 * sd,
            phid,
            (speed + half * phid) / r,
            (speed - half * phid) / r,
            sd,
        ]
    )


# |p'(s)|.
def _l(path, s: float) -> float:
    d = path.derivs(s)
    return math.hypot(d[1], d[6])


# |p'(s)| at many s.
def _speed(path, s: np.ndarray) -> np.ndarray:
    d = path.derivs_v(s)
    return np.hypot(d[:, 1], d[:, 6])


# The tangent's turn per unit s, (x' y'' - y' x'') / |p'|², at many s.
def _turn_rate(path, s: np.ndarray) -> np.ndarray:
    d = path.derivs_v(s)
    return (d[:, 1] * d[:, 7] - d[:, 6] * d[:, 2]) / (d[:, 1] ** 2 + d[:, 6] ** 2)


# ∫ f(path, s) ds from a to b (b >= a): whole spans of a closed path as multiples of one span's
# integral, the rest by composite Gauss–Legendre on PANELS panels per span.
def _integral(path, a: float, b: float, f) -> float:
    laps = math.floor((b - a) / path.span) if path.closed else 0
    total = laps * _gauss(path, a, a + path.span, f) if laps else 0.0
    return total + _gauss(path, a + laps * path.span, b, f)


# Composite Gauss–Legendre over [a, b] (minus that over [b, a] for b < a) with panels of at
# most span / PANELS.
def _gauss(path, a: float, b: float, f) -> float:
    if b < a:
        return -_gauss(path, b, a, f)
    if b == a:
        return 0.0
    count = max(1, math.ceil((b - a) / (path.span / PANELS)))
    x, w = np.polynomial.legendre.leggauss(NODES)
    edges = np.linspace(a, b, count + 1)
    half = np.diff(edges)[:, None] / 2
    nodes = (edges[:-1, None] + half) + half * x[None, :]
    return float(np.sum(f(path, nodes.ravel()).reshape(nodes.shape) * w[None, :] * half))


# The s where the arc length from s0 reaches `distance` (Newton on the arc length, from whole
# spans of a closed path first).
def _s_after(path, s0: float, distance: float) -> float:
    s = s0
    if path.closed:
        lap = _gauss(path, s0, s0 + path.span, _speed)
        laps = math.floor(distance / lap)
        s, distance = s0 + laps * path.span, distance - laps * lap
        base = s
    else:
        base = s0
    s = base + distance / _l(path, base)
    for _ in range(60):
        step = (_gauss(path, base, s, _speed) - distance) / _l(path, s)
        s -= step
        if abs(step) <= 1e-15 * max(1.0, abs(s)):
            break
    return s
