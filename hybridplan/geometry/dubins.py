"""Shortest Dubins paths between two poses (forward motion, turning radius ``rho``), obstacles ignored.

Dubins (1957) showed that the shortest curvature-bounded forward path between two poses is one
of six words: ``LSL, RSR, LSR, RSL, RLR, LRL`` (L/R an arc of radius ``rho`` turning left/right, S a
straight segment). The closed forms below are those of Shkel & Lumelsky (2001), in coordinates
scaled by ``1 / rho`` and rotated so that the goal lies on the x axis. The length is a lower bound
of every path between the poses whose curvature stays within ``1 / rho``, among obstacles or not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["DubinsPath", "dubins_path", "dubins_length"]

_TWO_PI = 2.0 * math.pi
#: rounding slack of the words' existence tests (a tangency is a word with a zero-length segment)
_EPS = 1e-10


def _mod(x: float) -> float:
    """``x`` modulo ``2 pi`` in ``[0, 2 pi)``; a rounding error just below ``2 pi`` is an angle of 0,
    not a full loop."""
    y = x - _TWO_PI * math.floor(x / _TWO_PI)
    return 0.0 if y > _TWO_PI - 1e-10 else y


@dataclass(frozen=True)
class DubinsPath:
    """The shortest Dubins path: ``word`` (e.g. ``"LSR"``), the three segment lengths in units of
    ``rho`` (angles for arcs), the start pose and ``rho``."""

    word: str
    segments: tuple[float, float, float]
    start: tuple[float, float, float]
    rho: float

    @property
    def length(self) -> float:
        return self.rho * float(sum(self.segments))

    def sample(self, step: float) -> np.ndarray:
        """Poses ``(n, 3)`` (x, y, yaw) every ``step`` or closer along the path, both ends included."""
        x, y, h = self.start
        out = [(x, y, h)]
        for kind, seg in zip(self.word, self.segments):
            n = max(1, int(math.ceil(seg * self.rho / step)))
            for k in range(1, n + 1):
                out.append(_advance((x, y, h), kind, seg * k / n, self.rho))
            x, y, h = out[-1]
        return np.asarray(out)


def _advance(pose, kind: str, amount: float, rho: float):
    """The pose after ``amount`` (an angle for arcs, a length / rho for straights) of one segment."""
    x, y, h = pose
    if kind == "S":
        return (x + amount * rho * math.cos(h), y + amount * rho * math.sin(h), h)
    sign = 1.0 if kind == "L" else -1.0
    cx, cy = x - sign * rho * math.sin(h), y + sign * rho * math.cos(h)
    h1 = h + sign * amount
    return (cx + sign * rho * math.sin(h1), cy - sign * rho * math.cos(h1), h1)


def _words(a: float, b: float, d: float):
    sa, sb, ca, cb = math.sin(a), math.sin(b), math.cos(a), math.cos(b)
    cab = math.cos(a - b)
    out = {}
    p2 = 2 + d * d - 2 * cab + 2 * d * (sa - sb)
    if p2 >= -_EPS:
        p2 = max(p2, 0.0)
        tmp = math.atan2(cb - ca, d + sa - sb)
        out["LSL"] = (_mod(-a + tmp), math.sqrt(p2), _mod(b - tmp))
    p2 = 2 + d * d - 2 * cab + 2 * d * (sb - sa)
    if p2 >= -_EPS:
        p2 = max(p2, 0.0)
        tmp = math.atan2(ca - cb, d - sa + sb)
        out["RSR"] = (_mod(a - tmp), math.sqrt(p2), _mod(-b + tmp))
    p2 = -2 + d * d + 2 * cab + 2 * d * (sa + sb)
    if p2 >= -_EPS:
        p2 = max(p2, 0.0)
        p = math.sqrt(p2)
        tmp = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        out["LSR"] = (_mod(-a + tmp), p, _mod(-_mod(b) + tmp))
    p2 = -2 + d * d + 2 * cab - 2 * d * (sa + sb)
    if p2 >= -_EPS:
        p2 = max(p2, 0.0)
        p = math.sqrt(p2)
        tmp = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        out["RSL"] = (_mod(a - tmp), p, _mod(b - tmp))
    tmp = (6.0 - d * d + 2 * cab + 2 * d * (sa - sb)) / 8.0
    if abs(tmp) <= 1 + _EPS:
        tmp = min(max(tmp, -1.0), 1.0)
        p = _mod(_TWO_PI - math.acos(tmp))
        t = _mod(a - math.atan2(ca - cb, d - sa + sb) + p / 2.0)
        out["RLR"] = (t, p, _mod(a - b - t + p))
    tmp = (6.0 - d * d + 2 * cab + 2 * d * (sb - sa)) / 8.0
    if abs(tmp) <= 1 + _EPS:
        tmp = min(max(tmp, -1.0), 1.0)
        p = _mod(_TWO_PI - math.acos(tmp))
        t = _mod(-a - math.atan2(ca - cb, d + sa - sb) + p / 2.0)
        out["LRL"] = (t, p, _mod(_mod(b) - a - t + p))
    return out


def dubins_path(start, goal, rho: float) -> DubinsPath:
    """The shortest Dubins path from pose ``start`` ``(x, y, yaw)`` to pose ``goal``, radius ``rho > 0``."""
    x0, y0, h0 = (float(v) for v in start)
    x1, y1, h1 = (float(v) for v in goal)
    dx, dy = x1 - x0, y1 - y0
    d = math.hypot(dx, dy) / rho
    theta = _mod(math.atan2(dy, dx)) if d > 0 else 0.0
    a, b = _mod(h0 - theta), _mod(h1 - theta)
    words = _words(a, b, d)
    word = min(words, key=lambda w: sum(words[w]))
    return DubinsPath(word, tuple(float(v) for v in words[word]), (x0, y0, h0), float(rho))


def dubins_length(start, goal, rho: float) -> float:
    """Length of the shortest Dubins path (a lower bound of every path with curvature <= 1 / rho)."""
    return dubins_path(start, goal, rho).length
