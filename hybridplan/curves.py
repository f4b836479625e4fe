"""Curves: clamped B-splines of any degree, composite C1 cubic Bezier curves and interpolating
cubic splines, all represented as :class:`BSplineCurve`.

Every curve family used by the planners is a *linear* map from a set of points (control points or
via points) to B-spline coefficients. :class:`CurveFamily` holds that map and caches the basis
matrices, so a whole swarm of candidate point sets evaluates in one matrix product::

    samples = family.sample_matrix(100) @ points      # points (particles, n_points, 2)

Basis functions come from the Cox-de Boor recursion (the seed paper's eq. 6-7).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

from .errors import OptionsError

__all__ = [
    "clamped_uniform_knots",
    "basis_matrix",
    "BSplineCurve",
    "CurveFamily",
    "curve_family",
    "CURVE_KINDS",
]

CURVE_KINDS = ("bspline", "bezier", "spline")


def clamped_uniform_knots(n_ctrl: int, degree: int) -> np.ndarray:
    """Clamped uniform knot vector on ``[0, 1]`` for ``n_ctrl`` control points, length ``n_ctrl + degree + 1``."""
    if degree < 1 or n_ctrl < degree + 1:
        raise OptionsError("n_ctrl", f"at least degree + 1 = {degree + 1} control points", n_ctrl)
    n_inner = n_ctrl - degree - 1
    inner = np.linspace(0.0, 1.0, n_inner + 2)[1:-1]
    return np.concatenate([np.zeros(degree + 1), inner, np.ones(degree + 1)])


def _degree0(knots: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Degree-0 basis ``(m, len(knots) - 1)``; the last non-empty span is closed on the right."""
    lo, hi = knots[:-1], knots[1:]
    n0 = ((u[:, None] >= lo) & (u[:, None] < hi)).astype(float)
    nonempty = np.nonzero(hi > lo)[0]
    last = nonempty[-1]
    at_end = u >= knots[last + 1]
    n0[at_end] = 0.0
    n0[at_end, last] = 1.0
    return n0


def _safe_inv(x: np.ndarray) -> np.ndarray:
    # 0/0 := 0 in the Cox-de Boor recursion (repeated knots)
    return np.divide(1.0, x, out=np.zeros_like(x), where=x > 0)


def basis_matrix(knots: np.ndarray, degree: int, u: np.ndarray, deriv: int = 0) -> np.ndarray:
    """B-spline basis functions (or their derivatives) by the Cox-de Boor recursion.

    Parameters
    ----------
    knots : ndarray, shape (n_ctrl + degree + 1,)
        Non-decreasing knot vector.
    degree : int
        Polynomial degree ``p``.
    u : ndarray, shape (m,)
        Parameters in ``[knots[p], knots[-p-1]]``.
    deriv : int
        Derivative order (0 for values).

    Returns
    -------
    ndarray, shape (m, n_ctrl)
        ``B[j, i] = d^deriv N_{i,p}(u_j) / du^deriv``.
    """
    knots = np.asarray(knots, dtype=float)
    u = np.atleast_1d(np.asarray(u, dtype=float))
    n_ctrl = len(knots) - degree - 1
    if deriv > degree:
        return np.zeros((len(u), n_ctrl))
    u = np.clip(u, knots[degree], knots[-degree - 1])
    b = _degree0(knots, u)
    low = degree - deriv
    for q in range(1, low + 1):
        n_q = len(knots) - q - 1
        i = np.arange(n_q)
        left = (u[:, None] - knots[i]) * _safe_inv(knots[i + q] - knots[i])
        right = (knots[i + q + 1] - u[:, None]) * _safe_inv(knots[i + q + 1] - knots[i + 1])
        b = left * b[:, :n_q] + right * b[:, 1 : n_q + 1]
    for q in range(low + 1, degree + 1):
        # derivative recursion: d/du N_{i,q} = q (N_{i,q-1}/(t_{i+q}-t_i) - N_{i+1,q-1}/(t_{i+q+1}-t_{i+1}))
        n_q = len(knots) - q - 1
        i = np.arange(n_q)
        a = q * _safe_inv(knots[i + q] - knots[i])
        c = q * _safe_inv(knots[i + q + 1] - knots[i + 1])
        b = a * b[:, :n_q] - c * b[:, 1 : n_q + 1]
    return b[:, :n_ctrl]


_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)


@lru_cache(maxsize=8)
def _bezier_speed_rule(p: int) -> tuple[np.ndarray, np.ndarray]:
    """The rule of :attr:`BSplineCurve.length` on one Bezier piece of degree ``p``: the derivative of
    the Bernstein basis at 8 Gauss-Legendre nodes of each of 16 equal pieces of ``[0, 1]``, ``(128, p + 1)``,
    and the nodes' weights ``(128,)``."""
    from math import comb

    edges = np.linspace(0.0, 1.0, 17)
    half = 0.5 * np.diff(edges)
    t = ((0.5 * (edges[1:] + edges[:-1]))[:, None] + half[:, None] * _GL_X).ravel()
    w = (half[:, None] * _GL_W).ravel()
    # d/dt of sum_i B_i(t) b_i is p * sum_i B_{i, p-1}(t) (b_{i+1} - b_i)
    lower = np.array([[comb(p - 1, i) * x**i * (1 - x) ** (p - 1 - i) for i in range(p)] for x in t])
    diff = np.zeros((p, p + 1))
    diff[np.arange(p), np.arange(p)] = -1.0
    diff[np.arange(p), np.arange(1, p + 1)] = 1.0
    return p * lower @ diff, w


def bezier_length(points: np.ndarray) -> float:
    """The arc length of a chain of Bezier pieces, ``points`` ``(n_pieces, p + 1, 2)`` (degree ``p >= 1``).

    The same quadrature as :attr:`BSplineCurve.length` (8-point Gauss-Legendre on 16 pieces of every
    span), on the pieces' Bezier points instead of the spline: no knot vector and no spline evaluation,
    so it costs one small matrix product (the corridor refinement measures every iterate with it).
    """
    points = np.asarray(points, dtype=float)
    d, w = _bezier_speed_rule(points.shape[1] - 1)
    v = np.tensordot(d, points, axes=([1], [1]))  # (nodes, pieces, 2)
    return float(w @ np.hypot(v[..., 0], v[..., 1]).sum(axis=1))


def bezier_matrices(knots: np.ndarray, degree: int) -> np.ndarray:
    """Per knot span, the matrix taking its ``degree + 1`` B-spline control points to its Bezier points.

    Span ``s`` is ``[knots[s + p], knots[s + p + 1]]`` and is controlled by points ``s .. s + p``; its
    Bezier control points ``M[s] @ ctrl[s : s + p + 1]`` describe the same polynomial piece, and the
    piece lies in their convex hull (which is inside the hull of the B-spline points, and much
    tighter). Spans of zero length get the identity.

    Returns
    -------
    ndarray (n_ctrl - degree, degree + 1, degree + 1)
    """
    return _bezier_matrices(tuple(float(k) for k in knots), int(degree))


@lru_cache(maxsize=256)
def _bezier_matrices(knots: tuple, p: int) -> np.ndarray:
    from math import comb

    t = np.asarray(knots)
    n = len(t) - p - 1
    # interior nodes: at a span's end the basis would be evaluated in the next span, which differs
    # from this span's polynomial where the curve may jump (an interior knot of multiplicity p + 1)
    tau = (np.arange(p + 1) + 0.5) / (p + 1)
    bern = np.array([[comb(p, i) * x**i * (1 - x) ** (p - i) for i in range(p + 1)] for x in tau])
    out = np.tile(np.eye(p + 1), (n - p, 1, 1))
    a, b = t[p:n], t[p + 1:n + 1]
    spans = np.flatnonzero(b > a)
    if len(spans):
        # every span's nodes in one basis evaluation (each row is computed on its own, so the values
        # are those of one evaluation per span), then the span's own block of columns
        u = (a[spans, None] + (b - a)[spans, None] * tau).ravel()
        basis = basis_matrix(t, p, u).reshape(len(spans), p + 1, n)
        cols = spans[:, None] + np.arange(p + 1)
        v = np.take_along_axis(basis, cols[:, None, :], axis=2)
        out[spans] = np.linalg.solve(bern, v)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class BSplineCurve:
    """A planar B-spline curve, compatible with ``scipy.interpolate.BSpline(knots, control_points, degree)``.

    Parameters
    ----------
    control_points : ndarray, shape (n, 2)
    degree : int
    knots : ndarray, shape (n + degree + 1,)
        Non-decreasing; the curve is defined on ``[knots[degree], knots[-degree-1]]``.
    """

    control_points: np.ndarray
    degree: int
    knots: np.ndarray

    def __post_init__(self):
        cp = np.array(self.control_points, dtype=float)
        kn = np.array(self.knots, dtype=float)
        if cp.ndim != 2 or cp.shape[1] != 2:
            raise OptionsError("control_points", "an array of shape (n, 2)", cp.shape)
        if len(kn) != len(cp) + self.degree + 1:
            raise OptionsError("knots", f"{len(cp) + self.degree + 1} knots (n + degree + 1)", len(kn))
        if np.any(np.diff(kn) < 0) or not np.all(np.isfinite(kn)) or not np.all(np.isfinite(cp)):
            raise OptionsError("knots", "finite, non-decreasing knots and control points", kn)
        cp.setflags(write=False)
        kn.setflags(write=False)
        object.__setattr__(self, "control_points", cp)
        object.__setattr__(self, "knots", kn)

    @classmethod
    def clamped(cls, control_points: np.ndarray, degree: int = 3) -> "BSplineCurve":
        """Clamped uniform B-spline on ``[0, 1]`` through the first and last control points."""
        cp = np.asarray(control_points, dtype=float)
        return cls(cp, degree, clamped_uniform_knots(len(cp), degree))

    @property
    def domain(self) -> tuple[float, float]:
        return float(self.knots[self.degree]), float(self.knots[-self.degree - 1])

    def parameters(self, n: int) -> np.ndarray:
        """``n`` evenly spaced parameters over the domain."""
        a, b = self.domain
        return np.linspace(a, b, n)

    def __call__(self, u: np.ndarray, deriv: int = 0) -> np.ndarray:
        """Points (or derivatives) at parameters ``u`` ``(m,)``, shape ``(m, 2)``.

        Evaluated by scipy's de Boor routine (``O(m p^2)``; a dense basis matrix would cost
        ``O(m n)``), with ``u`` clipped to the domain like :func:`basis_matrix`.
        """
        u = np.clip(np.atleast_1d(np.asarray(u, dtype=float)), *self.domain)
        if deriv > self.degree:
            return np.zeros((len(u), 2))
        return self._scipy(u, nu=deriv)

    @cached_property
    def _scipy(self):
        from scipy.interpolate import BSpline

        return BSpline(self.knots, self.control_points, self.degree, extrapolate=False)

    def sample(self, n: int) -> np.ndarray:
        """``n`` points at evenly spaced parameters, shape ``(n, 2)``."""
        return self(self.parameters(n))

    def derivative(self) -> "BSplineCurve":
        """The hodograph: a B-spline of degree ``p - 1`` on the same domain."""
        p = self.degree
        if p < 1:
            raise OptionsError("degree", "degree >= 1 to differentiate", p)
        t, c = self.knots, self.control_points
        span = t[p + 1 : len(c) + p] - t[1 : len(c)]
        q = p * (c[1:] - c[:-1]) * _safe_inv(span)[:, None]
        return BSplineCurve(q, p - 1, t[1:-1])

    def curvature(self, u: np.ndarray) -> np.ndarray:
        """Signed curvature ``(x'y'' - y'x'') / |C'|^3`` at ``u``, 1/m; ``nan`` where the speed is 0."""
        d1 = self(u, 1)
        d2 = self(u, 2)
        num = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
        speed = np.linalg.norm(d1, axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(speed > 0, num / speed**3, np.nan)

    @cached_property
    def length(self) -> float:
        """Arc length by 8-point Gauss-Legendre quadrature on 16 pieces of every knot span."""
        a, b = self.domain
        edges = np.unique(self.knots[(self.knots >= a) & (self.knots <= b)])
        # every span cut in 16 at once: np.linspace with array ends uses the scalar call's arithmetic
        fine = np.unique(np.linspace(edges[:-1], edges[1:], 17, axis=1))
        lo, hi = fine[:-1], fine[1:]
        half = 0.5 * (hi - lo)
        u = (0.5 * (hi + lo))[:, None] + half[:, None] * _GL_X
        v = self(u.ravel(), 1)
        # |v| as np.linalg.norm computes it (a sum of two squares), without its overhead
        speed = np.sqrt(v[:, 0] * v[:, 0] + v[:, 1] * v[:, 1]).reshape(u.shape)
        return float(np.sum(half * (speed @ _GL_W)))

    def bezier_points(self) -> np.ndarray:
        """The Bezier control points of every knot span, ``(n_spans, degree + 1, 2)``; each span of
        the curve lies in the convex hull of its row."""
        p = self.degree
        m = bezier_matrices(self.knots, p)
        idx = np.arange(len(m))[:, None] + np.arange(p + 1)[None, :]
        return np.einsum("sij,sjk->sik", m, self.control_points[idx])

    def to_scipy(self):
        """The same curve as a ``scipy.interpolate.BSpline``."""
        from scipy.interpolate import BSpline

        return BSpline(self.knots, self.control_points, self.degree)


@dataclass(frozen=True, eq=False)
class CurveFamily:
    """A linear family of curves: ``n_points`` points ``(n_points, 2)`` map to a :class:`BSplineCurve`.

    The first and last point are the path's start and goal; every family interpolates both.

    Attributes
    ----------
    kind : str
        ``"bspline"`` (points are control points), ``"bezier"`` (composite C1 cubic Bezier through the
        points as via points) or ``"spline"`` (not-a-knot interpolating cubic spline through them, as
        MATLAB's ``spline`` and the Yarpiz PSO path planner).
    n_points : int
    degree : int
    knots : ndarray
    coefficient_map : ndarray, shape (n_ctrl, n_points)
        B-spline control points = ``coefficient_map @ points``.
    """

    kind: str
    n_points: int
    degree: int
    knots: np.ndarray
    coefficient_map: np.ndarray

    def curve(self, points: np.ndarray) -> BSplineCurve:
        """The curve of one point set ``(n_points, 2)``."""
        return BSplineCurve(self.coefficient_map @ np.asarray(points, dtype=float), self.degree, self.knots)

    def sample_matrix(self, n_samples: int, deriv: int = 0) -> np.ndarray:
        """``(n_samples, n_points)`` matrix mapping points to samples at evenly spaced parameters."""
        return _sample_matrix(self, n_samples, deriv)

    def samples(self, points: np.ndarray, n_samples: int) -> np.ndarray:
        """Samples of a batch of point sets ``(..., n_points, 2)`` -> ``(..., n_samples, 2)``."""
        return np.matmul(self.sample_matrix(n_samples), points)


@lru_cache(maxsize=256)
def _sample_matrix(family: CurveFamily, n_samples: int, deriv: int) -> np.ndarray:
    u = np.linspace(family.knots[family.degree], family.knots[-family.degree - 1], n_samples)
    m = basis_matrix(family.knots, family.degree, u, deriv) @ family.coefficient_map
    m.setflags(write=False)
    return m


@lru_cache(maxsize=128)
def curve_family(kind: str, n_points: int, degree: int = 3) -> CurveFamily:
    """The cached :class:`CurveFamily` of a kind and size.

    Parameters
    ----------
    kind : {"bspline", "bezier", "spline"}
    n_points : int
        Number of points including start and goal (>= 2).
    degree : int
        B-spline degree (``"bspline"`` only; clamped to ``n_points - 1``). Bezier and spline are cubic
        (a spline through fewer than 4 points has degree ``n_points - 1``).
    """
    if kind not in CURVE_KINDS:
        raise OptionsError("curve", f"one of {CURVE_KINDS}", kind)
    if not isinstance(n_points, (int, np.integer)) or n_points < 2:
        raise OptionsError("n_points", "an integer >= 2", n_points)
    eye = np.eye(n_points)
    if kind == "bspline":
        if not isinstance(degree, (int, np.integer)) or degree < 1:
            raise OptionsError("degree", "an integer >= 1", degree)
        p = int(min(degree, n_points - 1))
        knots = clamped_uniform_knots(n_points, p)
        cmap = eye
    elif kind == "bezier":
        p, knots, cmap = 3, *_bezier_map(n_points)
    else:
        from scipy.interpolate import make_interp_spline

        p = int(min(3, n_points - 1))
        spl = make_interp_spline(np.linspace(0.0, 1.0, n_points), eye, k=p)
        knots, cmap = spl.t, spl.c
    knots = np.asarray(knots, dtype=float)
    cmap = np.asarray(cmap, dtype=float)
    knots.setflags(write=False)
    cmap.setflags(write=False)
    return CurveFamily(kind, int(n_points), p, knots, cmap)


def _bezier_map(n_points: int) -> tuple[np.ndarray, np.ndarray]:
    """Composite C1 cubic Bezier through via points W_0..W_k (the seed's eq. 3-5).

    Segment i runs from W_i to W_{i+1} with inner control points ``W_i + T_i/3`` and
    ``W_{i+1} - T_{i+1}/3``; tangents are central differences ``T_i = (W_{i+1} - W_{i-1}) / 2``
    (one-sided at the ends), so neighbouring segments share their joint's tangent: C1 with equal
    segment durations. As a B-spline this is a cubic with triple interior knots at ``i / k``.
    """
    k = n_points - 1
    tangent = np.zeros((n_points, n_points))
    for i in range(n_points):
        lo, hi = max(i - 1, 0), min(i + 1, k)
        tangent[i, hi] += 1.0 / (hi - lo)
        tangent[i, lo] -= 1.0 / (hi - lo)
    eye = np.eye(n_points)
    rows = [eye[0]]
    for i in range(k):
        rows += [eye[i] + tangent[i] / 3.0, eye[i + 1] - tangent[i + 1] / 3.0, eye[i + 1]]
    inner = np.repeat(np.arange(1, k) / k, 3)
    knots = np.concatenate([np.zeros(4), inner, np.ones(4)])
    return knots, np.asarray(rows)
