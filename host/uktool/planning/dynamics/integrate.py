"""An explicit Runge–Kutta integrator (Dormand–Prince 8(5,3), "DOP853") with dense output.

It is the same method, error norm and step control as scipy's solve_ivp(method="DOP853"); it
exists because importing scipy.integrate alone takes longer (~0.65 s) than a whole plan may.
The Butcher tableau is read from scipy's installed coefficient table without importing
scipy.integrate; `scipy_solve` runs solve_ivp itself (mission `solver.method: scipy-<NAME>`).
"""

from __future__ import annotations

import importlib.util
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np

SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0
Rhs = Callable[[float, np.ndarray], np.ndarray]  # f(t, y) = y'

ERROR_EXPONENT = -1.0 / 8.0
# Seconds of integration in one Solution of dop853_chunks (its dense output: ~0.5 MB for a
# diff_drive mission at the default tolerances).
CHUNK_SPAN_S = 50.0


@dataclass(frozen=True)
class Tableau:
    """DOP853 coefficients: 12 stages, 3 extra stages for dense output, error weights."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    e3: np.ndarray
    e5: np.ndarray
    stages: int
    extended: int


# Load the published DOP853 coefficients from scipy's data file (a plain numpy module).
@lru_cache(maxsize=1)
def tableau() -> Tableau:
    spec = importlib.util.find_spec("scipy")
    # scipy is a dependency, and a package: it has a spec with search locations
    assert spec is not None and spec.submodule_search_locations is not None
    path = Path(spec.submodule_search_locations[0]) / "integrate/_ivp/dop853_coefficients.py"
    mod: ModuleType
    if path.exists():
        mod_spec = importlib.util.spec_from_file_location("_uk_dop853_coefficients", path)
        # an existing .py path always gets a spec with a source loader
        assert mod_spec is not None and mod_spec.loader is not None
        mod = importlib.util.module_from_spec(mod_spec)
        mod_spec.loader.exec_module(mod)
    else:  # pragma: no cover - a different scipy layout
        from scipy.integrate._ivp import dop853_coefficients

        mod = dop853_coefficients
    return Tableau(mod.A, mod.B, mod.C, mod.D, mod.E3, mod.E5, mod.N_STAGES, mod.N_STAGES_EXTENDED)


class _Crossings:
    """Event location on a dense output (needs t_start, h, y_start, y_end and __call__)."""

    # provided by the subclasses (declared here for the type checker; not dataclass fields)
    t_start: np.ndarray
    h: np.ndarray
    y_start: np.ndarray
    y_end: np.ndarray

    if TYPE_CHECKING:

        def __call__(self, times: np.ndarray) -> np.ndarray: ...

    # First time component `index` reaches `target`, or None (bisection on the dense output).
    def first_crossing(self, index: int, target: float) -> float | None:
        ends = np.append(self.y_start[1:, index], self.y_end[index])
        start = self.y_start[:, index]
        hit = np.nonzero((start - target) * (ends - target) <= 0)[0]
        if not len(hit):
            return None
        k = int(hit[0])
        lo, hi = self.t_start[k], self.t_start[k] + self.h[k]
        sign_lo = math.copysign(1.0, start[k] - target)
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if math.copysign(1.0, self(mid)[0, index] - target) == sign_lo:
                lo = mid
            else:
                hi = mid
            if hi - lo <= 1e-13 * max(1.0, abs(hi)):
                break
        return 0.5 * (lo + hi)


@dataclass
class Solution(_Crossings):
    """Accepted steps of one integration and their dense-output polynomials."""

    t_start: np.ndarray  # (steps,) start time of each step
    h: np.ndarray  # (steps,) step size
    y_start: np.ndarray  # (steps, n) state at the start of each step
    poly: np.ndarray  # (steps, 7, n) dense-output coefficients
    t_end: float
    y_end: np.ndarray
    n_fev: int
    next_step: float = math.inf  # the step size the integrator would have taken next
    stopped: bool = False  # ended by `stop` (dop853), not at t_end or a pause

    # State at the given times (inside [t_start[0], t_end]), one row per time.
    def __call__(self, times: np.ndarray) -> np.ndarray:
        times = np.atleast_1d(np.asarray(times, dtype=float))
        k = np.clip(np.searchsorted(self.t_start, times, side="right") - 1, 0, len(self.h) - 1)
        x = ((times - self.t_start[k]) / self.h[k])[:, None]
        return _dense_sum(self.poly[k], x) + self.y_start[k]


# RMS norm used by the error control.
def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x * x)))


# Hairer's initial step-size estimate.
def _initial_step(
    fun: Rhs, t0: float, y0: np.ndarray, f0: np.ndarray, rtol: float, atol: float, span: float
) -> float:
    scale = atol + np.abs(y0) * rtol
    d0, d1 = _rms(y0 / scale), _rms(f0 / scale)
    h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
    h0 = min(h0, span)
    f1 = fun(t0 + h0, y0 + h0 * f0)
    d2 = _rms((f1 - f0) / scale) / h0
    h1 = max(1e-6, h0 * 1e-3) if max(d1, d2) <= 1e-15 else (0.01 / max(d1, d2)) ** (1 / 8)
    return min(100 * h0, h1, span)


# One DOP853 step from (t, y, f) with size h: new state, new slope, error norm, stage matrix.
def _step(
    fun: Rhs,
    tab: Tableau,
    t: float,
    y: np.ndarray,
    f: np.ndarray,
    h: float,
    rtol: float,
    atol: float,
    k_mat: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, float]:
    k_mat[0] = f
    for s in range(1, tab.stages):
        k_mat[s] = fun(t + tab.c[s] * h, y + h * (tab.a[s, :s] @ k_mat[:s]))
    y_new = y + h * (tab.b @ k_mat[: tab.stages])
    f_new = fun(t + h, y_new)
    k_mat[tab.stages] = f_new
    scale = atol + np.maximum(np.abs(y), np.abs(y_new)) * rtol
    k13 = k_mat[: tab.stages + 1]
    err5 = (tab.e5 @ k13) / scale
    err3 = (tab.e3 @ k13) / scale
    e5, e3 = float(err5 @ err5), float(err3 @ err3)
    if e5 == 0.0 and e3 == 0.0:
        return y_new, f_new, 0.0
    return y_new, f_new, abs(h) * e5 / math.sqrt((e5 + 0.01 * e3) * len(y))


# Dense-output coefficients of an accepted step (three extra stages).
def _dense(
    fun: Rhs,
    tab: Tableau,
    t: float,
    y: np.ndarray,
    f: np.ndarray,
    h: float,
    y_new: np.ndarray,
    f_new: np.ndarray,
    k_mat: np.ndarray,
) -> np.ndarray:
    for s in range(tab.stages + 1, tab.extended):
        k_mat[s] = fun(t + tab.c[s] * h, y + h * (tab.a[s, :s] @ k_mat[:s]))
    poly = np.empty((7, len(y)))
    dy = y_new - y
    poly[0] = dy
    poly[1] = h * f - dy
    poly[2] = 2 * dy - h * (f_new + f)
    poly[3:] = h * (tab.d @ k_mat)
    return poly


# Integrate y' = fun(t, y) from t0 to t_end with DOP853 and keep the dense output.
def dop853(
    fun: Callable,
    t0: float,
    y0: np.ndarray,
    t_end: float,
    rtol: float,
    atol: float,
    max_step: float = math.inf,
    stop: tuple[int, float] | None = None,
    first_step: float | None = None,
    pause: float = math.inf,
) -> Solution:
    """`stop` = (index, target): end after the step where y[index] reaches target (rising), at the
    time it does; `first_step` replaces the initial estimate (a restart keeps its step size).
    `pause`: end at the first accepted step that reaches it (before t_end); a call from there with
    first_step = next_step takes exactly the steps this one would have taken next."""
    tab = tableau()
    calls = [0]

    def counted(t: float, y: np.ndarray) -> np.ndarray:
        calls[0] += 1
        return fun(t, y)

    y = np.array(y0, dtype=float)
    t, f = t0, counted(t0, y)
    h = first_step or _initial_step(counted, t0, y, f, rtol, atol, min(max_step, t_end - t0))
    k_mat = np.empty((tab.extended, len(y)))
    starts, sizes, ys, polys = [], [], [], []
    rejected = False
    while t < t_end:
        h = min(h, max_step, t_end - t)
        if t_end - (t + h) < 1e-12 * max(1.0, abs(t_end)):
            h = t_end - t
        y_new, f_new, err = _step(counted, tab, t, y, f, h, rtol, atol, k_mat)
        if err > 1.0:
            h *= max(MIN_FACTOR, SAFETY * err**ERROR_EXPONENT)
            rejected = True
            if h < min_step(t):
                raise FloatingPointError(f"step size underflow at t = {t:.6g} s")
            continue
        polys.append(_dense(counted, tab, t, y, f, h, y_new, f_new, k_mat))
        starts.append(t)
        sizes.append(h)
        ys.append(y)
        if stop is not None and y_new[stop[0]] >= stop[1]:
            t_hit = t + h * _rising_root(polys[-1][:, stop[0]], y[stop[0]], stop[1])
            y_hit = _dense_state(polys[-1], y, (t_hit - t) / h)
            return Solution(
                np.array(starts),
                np.array(sizes),
                np.array(ys),
                np.array(polys),
                t_hit,
                y_hit,
                calls[0],
                h,
                stopped=True,
            )
        factor = MAX_FACTOR if err == 0.0 else min(MAX_FACTOR, SAFETY * err**ERROR_EXPONENT)
        t, y, f = (t_end if h == t_end - t else t + h), y_new, f_new
        h *= min(1.0, factor) if rejected else factor
        rejected = False
        if pause <= t < t_end:
            break
    return Solution(
        np.array(starts), np.array(sizes), np.array(ys), np.array(polys), t, y, calls[0], h
    )


# dop853 from t0 to t_end as consecutive Solutions of about `span` seconds each (every one
# paused at a step's end, the next started there with its step size: the steps are those of one
# call), so that no more than one span's dense output need be held at once.
def dop853_chunks(
    fun: Callable,
    t0: float,
    y0: np.ndarray,
    t_end: float,
    rtol: float,
    atol: float,
    max_step: float = math.inf,
    stop: tuple[int, float] | None = None,
    first_step: float | None = None,
    span: float = CHUNK_SPAN_S,
) -> Iterator[Solution]:
    t, y, h = t0, y0, first_step
    while True:
        sol = dop853(fun, t, y, t_end, rtol, atol, max_step, stop, h, pause=t + span)
        yield sol
        if sol.stopped or sol.t_end >= t_end:
            return
        t, y, h = sol.t_end, sol.y_end, sol.next_step


# The smallest step the integrator may take at t: ten units in the last place of t (below it,
# t + h rounds back to t). An absolute floor, not one relative to |t| beside a fixed atol: a long
# mission's late steps are as small as its early ones.
def min_step(t: float) -> float:
    return 10.0 * abs(math.nextafter(t, math.inf) - t)


# State of one step's dense output at the fraction x of the step.
def _dense_state(poly: np.ndarray, y_start: np.ndarray, x: float) -> np.ndarray:
    return _dense_sum(poly, x) + y_start


# The dense-output polynomial (coefficients along axis -2) at the step fraction x, minus y_start.
def _dense_sum(coeffs: np.ndarray, x) -> np.ndarray:
    count = coeffs.shape[-2]
    out = np.zeros(coeffs[..., 0, :].shape)
    for i in range(count - 1, -1, -1):
        out += coeffs[..., i, :]
        out *= x if (count - 1 - i) % 2 == 0 else (1.0 - x)
    return out


# Fraction x ∈ (0, 1] of a step where one component's dense output first reaches target from
# below (bisection on its polynomial; the value at 0 is below target, at 1 at or above it).
def _rising_root(coeffs: np.ndarray, start: float, target: float) -> float:
    c = coeffs.tolist()

    def value(x: float) -> float:
        out = 0.0
        for i in range(len(c) - 1, -1, -1):
            out = (out + c[i]) * (x if (len(c) - 1 - i) % 2 == 0 else 1.0 - x)
        return out + start

    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if value(mid) >= target:
            hi = mid
        else:
            lo = mid
        if hi - lo <= 1e-16:
            break
    return hi


class ScipySolution(_Crossings):
    """A solve_ivp result with the same interface as Solution."""

    def __init__(self, sol: Any) -> None:  # scipy's OdeResult (scipy has no type information)
        self.sol = sol
        self.t_start, self.h = sol.t[:-1], np.diff(sol.t)
        self.y_start, self.y_end = sol.y[:, :-1].T, sol.y[:, -1]
        self.t_end, self.n_fev = float(sol.t[-1]), sol.nfev

    # State at the given times, one row per time.
    def __call__(self, times: np.ndarray) -> np.ndarray:
        return self.sol.sol(np.atleast_1d(np.asarray(times, dtype=float))).T


# Integrate with scipy's solve_ivp (method "DOP853", "RK45", "Radau", ...) for comparison.
def scipy_solve(
    fun: Callable,
    t0: float,
    y0: np.ndarray,
    t_end: float,
    rtol: float,
    atol: float,
    method: str = "DOP853",
    max_step: float = math.inf,
) -> ScipySolution:
    from scipy.integrate import solve_ivp

    sol = solve_ivp(
        fun,
        (t0, t_end),
        y0,
        method=method,
        rtol=rtol,
        atol=atol,
        max_step=max_step,
        dense_output=True,
    )
    if not sol.success:
        raise FloatingPointError(sol.message)
    return ScipySolution(sol)
