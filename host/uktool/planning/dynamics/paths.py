"""Parametric plane paths p(s) with derivatives up to the fourth with respect to s.

Every path gives `derivs(s)` → (px, px', …, px'''', py, py', …, py'''') for one s (plain floats,
for the integrator) and `derivs_v(s)` → array (N, 10) for many. Closed paths repeat with
period `span`; open paths run over s ∈ [0, span].
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

HALF_PI = math.pi / 2


# Rotate the derivative pairs (dx_k, dy_k) by angle rho and add the centre to order 0.
def _place(dx, dy, cx, cy, rho, lib):
    c, s = math.cos(rho), math.sin(rho)
    xs = [c * a - s * b for a, b in zip(dx, dy, strict=True)]
    ys = [s * a + c * b for a, b in zip(dx, dy, strict=True)]
    xs[0] = xs[0] + cx
    ys[0] = ys[0] + cy
    return xs + ys


# _place for one s with the rotation's cosine c and sine n given: the same arithmetic, unrolled.
def _placed(dx, dy, c, n, cx, cy) -> list[float]:
    x0, x1, x2, x3, x4 = dx
    y0, y1, y2, y3, y4 = dy
    return [
        (c * x0 - n * y0) + cx,
        c * x1 - n * y1,
        c * x2 - n * y2,
        c * x3 - n * y3,
        c * x4 - n * y4,
        (n * x0 + c * y0) + cy,
        n * x1 + c * y1,
        n * x2 + c * y2,
        n * x3 + c * y3,
        n * x4 + c * y4,
    ]


@dataclass(frozen=True)
class Conic:
    """Ellipse (circle when a = b): c + Rot(ρ)·(a cos u, b sin u), u = u0 + σ s, period 2π."""

    a: float
    b: float
    cx: float = 0.0
    cy: float = 0.0
    rho: float = 0.0
    u0: float = 0.0
    sigma: float = 1.0  # +1 counter-clockwise, −1 clockwise
    closed: bool = True
    span: float = 2 * math.pi

    # Derivatives at one s (the integrator's inner loop: _place and _trig_derivs unrolled).
    def derivs(self, s: float) -> list[float]:
        ax, ay, c, n = self._scaled
        u = self.u0 + self.sigma * s
        cu, su = math.cos(u), math.sin(u)
        return _placed(
            (ax[0] * cu, ax[1] * -su, ax[2] * -cu, ax[3] * su, ax[4] * cu),
            (ay[0] * su, ay[1] * cu, ay[2] * -su, ay[3] * -cu, ay[4] * su),
            c,
            n,
            self.cx,
            self.cy,
        )

    # σ^k a and σ^k b (k = 0..4) and the rotation's cosine and sine, computed once.
    @cached_property
    def _scaled(self) -> tuple[tuple[float, ...], tuple[float, ...], float, float]:
        sg = self.sigma
        ax = tuple(sg**k * self.a for k in range(5))
        ay = tuple(sg**k * self.b for k in range(5))
        return ax, ay, math.cos(self.rho), math.sin(self.rho)

    # Derivatives at many s, shape (N, 10).
    def derivs_v(self, s: np.ndarray) -> np.ndarray:
        u, sg = self.u0 + self.sigma * np.asarray(s, float), self.sigma
        dx = [sg**k * self.a * np.cos(u + k * HALF_PI) for k in range(5)]
        dy = [sg**k * self.b * np.sin(u + k * HALF_PI) for k in range(5)]
        return np.stack(_place(dx, dy, self.cx, self.cy, self.rho, np), axis=-1)


@dataclass(frozen=True)
class Gerono:
    """Gerono figure-eight c + Rot(ρ)·(a sin u, b sin 2u), u = u0 + σ s, period 2π."""

    a: float
    b: float
    cx: float = 0.0
    cy: float = 0.0
    rho: float = 0.0
    u0: float = 0.0
    sigma: float = 1.0
    closed: bool = True
    span: float = 2 * math.pi

    # Derivatives at one s (the integrator's inner loop: _place and _trig_derivs unrolled).
    def derivs(self, s: float) -> list[float]:
        ax, ay, c, n = self._scaled
        u = self.u0 + self.sigma * s
        cu, su = math.cos(u), math.sin(u)
        c2, s2 = math.cos(2 * u), math.sin(2 * u)
        return _placed(
            (ax[0] * su, ax[1] * cu, ax[2] * -su, ax[3] * -cu, ax[4] * su),
            (ay[0] * s2, ay[1] * c2, ay[2] * -s2, ay[3] * -c2, ay[4] * s2),
            c,
            n,
            self.cx,
            self.cy,
        )

    # σ^k a and (2σ)^k b (k = 0..4) and the rotation's cosine and sine, computed once.
    @cached_property
    def _scaled(self) -> tuple[tuple[float, ...], tuple[float, ...], float, float]:
        sg = self.sigma
        ax = tuple(sg**k * self.a for k in range(5))
        ay = tuple((2 * sg) ** k * self.b for k in range(5))
        return ax, ay, math.cos(self.rho), math.sin(self.rho)

    # Derivatives at many s, shape (N, 10).
    def derivs_v(self, s: np.ndarray) -> np.ndarray:
        u, sg = self.u0 + self.sigma * np.asarray(s, float), self.sigma
        dx = [sg**k * self.a * np.sin(u + k * HALF_PI) for k in range(5)]
        dy = [(2 * sg) ** k * self.b * np.sin(2 * u + k * HALF_PI) for k in range(5)]
        return np.stack(_place(dx, dy, self.cx, self.cy, self.rho, np), axis=-1)


@dataclass(frozen=True)
class Line:
    """Straight line from (x0, y0) along heading ρ; s is the distance in metres."""

    x0: float
    y0: float
    rho: float
    span: float  # length, m
    closed: bool = False

    # Derivatives at one s.
    def derivs(self, s: float) -> list[float]:
        c, n = math.cos(self.rho), math.sin(self.rho)
        return [self.x0 + c * s, c, 0.0, 0.0, 0.0, self.y0 + n * s, n, 0.0, 0.0, 0.0]

    # Derivatives at many s, shape (N, 10).
    def derivs_v(self, s: np.ndarray) -> np.ndarray:
        s = np.asarray(s, float)
        out = np.zeros((len(s), 10))
        c, n = math.cos(self.rho), math.sin(self.rho)
        out[:, 0], out[:, 1], out[:, 5], out[:, 6] = self.x0 + c * s, c, self.y0 + n * s, n
        return out


# Second derivatives of a cubic spline through values y at knots t (natural or periodic).
def _spline_moments(t: np.ndarray, y: np.ndarray, periodic: bool) -> np.ndarray:
    n = len(t)
    h = np.diff(t)
    mat = np.zeros((n, n))
    rhs = np.zeros(n)
    for i in range(1, n - 1):
        mat[i, i - 1], mat[i, i], mat[i, i + 1] = h[i - 1], 2 * (h[i - 1] + h[i]), h[i]
        rhs[i] = 6 * ((y[i + 1] - y[i]) / h[i] - (y[i] - y[i - 1]) / h[i - 1])
    if periodic:  # knot n-1 equals knot 0: tie moment and slope across the seam
        mat[0, 0], mat[0, n - 1] = 1.0, -1.0
        mat[n - 1, 0], mat[n - 1, 1] = 2 * h[0], h[0]
        mat[n - 1, n - 2], mat[n - 1, n - 1] = h[-1], 2 * h[-1]
        rhs[n - 1] = 6 * ((y[1] - y[0]) / h[0] - (y[-1] - y[-2]) / h[-1])
    else:
        mat[0, 0] = mat[n - 1, n - 1] = 1.0
    return np.linalg.solve(mat, rhs)


@dataclass(frozen=True)
class Spline:
    """Cubic spline through waypoints, parameterised by chord length s (m); closed = periodic."""

    knots: tuple[float, ...]
    coeffs: tuple[tuple[tuple[float, float, float, float], ...], ...]  # [axis][segment] c0..c3
    closed: bool
    span: float

    # Build the spline through the points (for a closed spline the first point is appended).
    @classmethod
    def through(cls, points: list[tuple[float, float]], closed: bool) -> Spline:
        pts = np.asarray(points, float)
        if closed:
            pts = np.vstack([pts, pts[:1]])
        t = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
        h = np.diff(t)
        axes = []
        for y in pts.T:
            m = _spline_moments(t, y, closed)
            c1 = (y[1:] - y[:-1]) / h - h * (2 * m[:-1] + m[1:]) / 6
            axes.append(tuple(zip(y[:-1], c1, m[:-1] / 2, (m[1:] - m[:-1]) / (6 * h), strict=True)))
        return cls(tuple(t.tolist()), tuple(axes), closed, float(t[-1]))

    # Segment index and local offset for a parameter value.
    def _locate(self, s: float) -> tuple[int, float]:
        if self.closed:
            s = s % self.span
        k = min(max(bisect.bisect_right(self.knots, s) - 1, 0), len(self.knots) - 2)
        return k, s - self.knots[k]

    # Derivatives at one s.
    def derivs(self, s: float) -> list[float]:
        k, d = self._locate(s)
        return _cubic_derivs([axis[k] for axis in self.coeffs], d)

    # Index of the segment holding s, counted across laps for a closed spline (lap · segments + j).
    def segment_index(self, s: float) -> int:
        lap = math.floor(s / self.span) if self.closed else 0
        j, _ = self._locate(s - lap * self.span)
        return lap * (len(self.knots) - 1) + j

    # Segment `index` (as segment_index counts) as a smooth cubic valid past its ends.
    def segment(self, index: int) -> SplineSegment:
        count = len(self.knots) - 1
        lap, j = divmod(index, count) if self.closed else (0, min(index, count - 1))
        origin = lap * self.span + self.knots[j]
        last = not self.closed and j == count - 1
        end = math.inf if last else lap * self.span + self.knots[j + 1]
        return SplineSegment(origin, end, tuple(axis[j] for axis in self.coeffs))

    # Derivatives at many s, shape (N, 10).
    def derivs_v(self, s: np.ndarray) -> np.ndarray:
        s = np.atleast_1d(np.asarray(s, float))
        if self.closed:
            s = np.mod(s, self.span)
        knots = np.asarray(self.knots)
        k = np.clip(np.searchsorted(knots, s, side="right") - 1, 0, len(knots) - 2)
        d = s - knots[k]
        out = np.zeros((len(s), 10))
        for axis, coeffs in enumerate(self.coeffs):
            c0, c1, c2, c3 = np.asarray(coeffs).T[:, k]
            col = 5 * axis
            out[:, col] = c0 + d * (c1 + d * (c2 + d * c3))
            out[:, col + 1] = c1 + d * (2 * c2 + 3 * d * c3)
            out[:, col + 2] = 2 * c2 + 6 * c3 * d
            out[:, col + 3] = 6 * c3
        return out


@dataclass(frozen=True)
class SplineSegment:
    """One cubic of a spline, extended past its knots: the integrator's path between two knots,
    where the spline's third derivative jumps (a step across a knot would be rejected again and
    again). `origin` and `end` are absolute s, laps included."""

    origin: float
    end: float
    coeffs: tuple[tuple[float, float, float, float], ...]  # [axis] c0..c3

    # Derivatives at one s (the same polynomial whichever side of the knots s is).
    def derivs(self, s: float) -> list[float]:
        return _cubic_derivs(self.coeffs, s - self.origin)


# Derivatives 0..4 of one cubic per axis at offset d into its segment.
def _cubic_derivs(coeffs, d: float) -> list[float]:
    out = []
    for c0, c1, c2, c3 in coeffs:
        out += [
            c0 + d * (c1 + d * (c2 + d * c3)),
            c1 + d * (2 * c2 + 3 * d * c3),
            2 * c2 + 6 * c3 * d,
            6 * c3,
            0.0,
        ]
    return out


# Length of a path over s ∈ [0, span] (composite Simpson on |p'(s)|).
def path_length(path, pieces: int = 4096) -> float:
    s = np.linspace(0.0, path.span, 2 * pieces + 1)
    d = path.derivs_v(s)
    speed = np.hypot(d[:, 1], d[:, 6])
    h = path.span / (2 * pieces)
    return float(h / 3 * (speed[0] + speed[-1] + 4 * speed[1:-1:2].sum() + 2 * speed[2:-1:2].sum()))


# Smallest |p'(s)| over the path (a zero means a cusp the robot cannot follow).
def min_param_speed(path, samples: int = 4001) -> float:
    d = path.derivs_v(np.linspace(0.0, path.span, samples))
    return float(np.hypot(d[:, 1], d[:, 6]).min())
