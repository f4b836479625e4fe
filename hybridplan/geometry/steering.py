"""Shortest Dubins and Reeds--Shepp paths as explicit pieces (straight segments and circular arcs).

OMPL's ``DubinsStateSpace`` / ``ReedsSheppStateSpace`` steer between two poses along the shortest
Dubins (forward only) or Reeds--Shepp (forward and reverse) path, but the 2.x Python bindings expose
only the path's total length (``getPath(s1, s2).length()``), not its segment types and lengths. This
module recomputes the same words in plain Python (Dubins 1957 / Shkel--Lumelsky's closed forms; the
Reeds--Shepp 1990 formulas 8.1--8.11 with time-flip, reflection and backwards symmetries, enumerated
in OMPL's order with OMPL's strict "shorter wins" rule) so that every piece can be checked exactly.
:mod:`hybridplan.methods.ompl.validators` compares each result with OMPL's own length and
interpolation and rejects a motion on any disagreement, so a difference between the two can only
cost completeness, never soundness.

A path is a list of :class:`Piece` in world coordinates. No ompl import here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Piece", "dubins_word", "reeds_shepp_word", "word_pieces", "shortest_pieces", "pieces_end",
           "sample_pieces"]

_TWO_PI = 2.0 * math.pi
_HALF_PI = 0.5 * math.pi
_ZERO = 10 * np.finfo(float).eps
_DUBINS_EPS = 1e-6


@dataclass(frozen=True)
class Piece:
    """One piece of a steering path.

    Attributes
    ----------
    kind : {"S", "L", "R"}
        Straight, left turn (counter-clockwise), right turn (clockwise), as driven.
    start : tuple of float
        ``(x, y, yaw)`` at the piece's start (yaw is the vehicle's heading).
    length : float
        Signed arc length in metres (negative: driven in reverse).
    rho : float
        Turning radius, metres (arcs).
    """

    kind: str
    start: tuple[float, float, float]
    length: float
    rho: float

    @property
    def center(self) -> np.ndarray:
        x, y, th = self.start
        side = 1.0 if self.kind == "L" else -1.0
        return np.array((x - side * self.rho * math.sin(th), y + side * self.rho * math.cos(th)))

    @property
    def start_angle(self) -> float:
        """Polar angle of the start point about :attr:`center` (arcs)."""
        th = self.start[2]
        return th - _HALF_PI if self.kind == "L" else th + _HALF_PI

    @property
    def sweep(self) -> float:
        """Signed angle swept about the centre, radians (positive counter-clockwise; arcs)."""
        a = self.length / self.rho
        return a if self.kind == "L" else -a

    def at(self, s: np.ndarray) -> np.ndarray:
        """Poses ``(n, 3)`` at signed arc lengths ``s`` (same sign as :attr:`length`) from the start."""
        s = np.asarray(s, dtype=float)
        x, y, th = self.start
        if self.kind == "S":
            return np.stack([x + s * math.cos(th), y + s * math.sin(th), np.full_like(s, th)], axis=-1)
        c = self.center
        ang = self.start_angle + (s / self.rho if self.kind == "L" else -s / self.rho)
        yaw = th + (s / self.rho if self.kind == "L" else -s / self.rho)
        return np.stack([c[0] + self.rho * np.cos(ang), c[1] + self.rho * np.sin(ang), yaw], axis=-1)

    def end(self) -> tuple[float, float, float]:
        e = self.at(np.array([self.length]))[0]
        return (float(e[0]), float(e[1]), float(e[2]))


def _mod2pi(x: float) -> float:
    """Into ``[0, 2 pi)``."""
    v = math.fmod(x, _TWO_PI)
    return v + _TWO_PI if v < 0 else v


def _mod_pi(x: float) -> float:
    """Into ``(-pi, pi]`` (the Reeds--Shepp formulas' convention)."""
    v = math.fmod(x, _TWO_PI)
    if v < -math.pi:
        v += _TWO_PI
    elif v > math.pi:
        v -= _TWO_PI
    return v


# ---------------------------------------------------------------------------------------------
# Dubins (normalised: unit radius, d = distance / rho)
# ---------------------------------------------------------------------------------------------


def dubins_word(d: float, alpha: float, beta: float) -> tuple[str, tuple[float, float, float]]:
    """Shortest Dubins word and its three normalised lengths (radians for arcs, radii for S)."""
    if d < _DUBINS_EPS and abs(alpha - beta) < _DUBINS_EPS:
        return "LSL", (0.0, 0.0, 0.0)
    sa, sb, ca, cb = math.sin(alpha), math.sin(beta), math.cos(alpha), math.cos(beta)
    cab = math.cos(alpha - beta)
    cands = []
    tmp = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sa - sb)  # LSL
    if tmp >= -_DUBINS_EPS:
        th = math.atan2(cb - ca, d + sa - sb)
        cands.append(("LSL", (_mod2pi(th - alpha), math.sqrt(max(tmp, 0.0)), _mod2pi(beta - th))))
    tmp = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sb - sa)  # RSR
    if tmp >= -_DUBINS_EPS:
        th = math.atan2(ca - cb, d - sa + sb)
        cands.append(("RSR", (_mod2pi(alpha - th), math.sqrt(max(tmp, 0.0)), _mod2pi(th - beta))))
    tmp = d * d - 2.0 + 2.0 * cab - 2.0 * d * (sa + sb)  # RSL
    if tmp >= -_DUBINS_EPS:
        p = math.sqrt(max(tmp, 0.0))
        th = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        cands.append(("RSL", (_mod2pi(alpha - th), p, _mod2pi(beta - th))))
    tmp = -2.0 + d * d + 2.0 * cab + 2.0 * d * (sa + sb)  # LSR
    if tmp >= -_DUBINS_EPS:
        p = math.sqrt(max(tmp, 0.0))
        th = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        cands.append(("LSR", (_mod2pi(th - alpha), p, _mod2pi(th - beta))))
    tmp = 0.125 * (6.0 - d * d + 2.0 * cab + 2.0 * d * (sa - sb))  # RLR
    if abs(tmp) < 1.0:
        p = _TWO_PI - math.acos(tmp)
        th = math.atan2(ca - cb, d - sa + sb)
        t = _mod2pi(alpha - th + 0.5 * p)
        cands.append(("RLR", (t, p, _mod2pi(alpha - beta - t + p))))
    tmp = 0.125 * (6.0 - d * d + 2.0 * cab + 2.0 * d * (sb - sa))  # LRL
    if abs(tmp) < 1.0:
        p = _TWO_PI - math.acos(tmp)
        th = math.atan2(cb - ca, d + sa - sb)
        t = _mod2pi(-alpha + th + 0.5 * p)
        cands.append(("LRL", (t, p, _mod2pi(beta - alpha - t + p))))
    best = min(cands, key=lambda c: sum(c[1]))  # min keeps the first of equals (OMPL's order)
    return best


# ---------------------------------------------------------------------------------------------
# Reeds--Shepp (normalised; x, y, phi of the goal in the start's frame)
# ---------------------------------------------------------------------------------------------


def _polar(x, y):
    return math.hypot(x, y), math.atan2(y, x)


def _tau_omega(u, v, xi, eta, phi):
    delta = _mod_pi(u - v)
    a = math.sin(u) - math.sin(delta)
    b = math.cos(u) - math.cos(delta) - 1.0
    t1 = math.atan2(eta * a - xi * b, xi * a + eta * b)
    t2 = 2.0 * (math.cos(delta) - math.cos(v) - math.cos(u)) + 3.0
    tau = _mod_pi(t1 + math.pi) if t2 < 0 else _mod_pi(t1)
    return tau, _mod_pi(tau - u + v - phi)


def _lpsplp(x, y, phi):  # 8.1
    u, t = _polar(x - math.sin(phi), y - 1.0 + math.cos(phi))
    if t >= -_ZERO:
        v = _mod_pi(phi - t)
        if v >= -_ZERO:
            return t, u, v
    return None


def _lpsprp(x, y, phi):  # 8.2
    u1, t1 = _polar(x + math.sin(phi), y - 1.0 - math.cos(phi))
    u1 *= u1
    if u1 >= 4.0:
        u = math.sqrt(u1 - 4.0)
        t = _mod_pi(t1 + math.atan2(2.0, u))
        v = _mod_pi(t - phi)
        if t >= -_ZERO and v >= -_ZERO:
            return t, u, v
    return None


def _lprml(x, y, phi):  # 8.3 / 8.4
    u1, theta = _polar(x - math.sin(phi), y - 1.0 + math.cos(phi))
    if u1 <= 4.0:
        u = -2.0 * math.asin(0.25 * u1)
        t = _mod_pi(theta + 0.5 * u + math.pi)
        v = _mod_pi(phi - t + u)
        if t >= -_ZERO and u <= _ZERO:
            return t, u, v
    return None


def _lprupluml(x, y, phi):  # 8.7 (L+ R+ L- R-)
    xi, eta = x + math.sin(phi), y - 1.0 - math.cos(phi)
    rho = 0.25 * (2.0 + math.hypot(xi, eta))
    if rho <= 1.0:
        u = math.acos(rho)
        t, v = _tau_omega(u, -u, xi, eta, phi)
        if t >= -_ZERO and v <= _ZERO:
            return t, u, v
    return None


def _lprumlumrp(x, y, phi):  # 8.8 (L+ R- L- R+)
    xi, eta = x + math.sin(phi), y - 1.0 - math.cos(phi)
    rho = (20.0 - xi * xi - eta * eta) / 16.0
    if 0.0 <= rho <= 1.0:
        u = -math.acos(rho)
        if u >= -_HALF_PI:
            t, v = _tau_omega(u, u, xi, eta, phi)
            if t >= -_ZERO and v >= -_ZERO:
                return t, u, v
    return None


def _lprmsmlm(x, y, phi):  # 8.9
    rho, theta = _polar(x - math.sin(phi), y - 1.0 + math.cos(phi))
    if rho >= 2.0:
        r = math.sqrt(rho * rho - 4.0)
        u = 2.0 - r
        t = _mod_pi(theta + math.atan2(r, -2.0))
        v = _mod_pi(phi - _HALF_PI - t)
        if t >= -_ZERO and u <= _ZERO and v <= _ZERO:
            return t, u, v
    return None


def _lprmsmrm(x, y, phi):  # 8.10
    xi, eta = x + math.sin(phi), y - 1.0 - math.cos(phi)
    rho, theta = _polar(-eta, xi)
    if rho >= 2.0:
        t = theta
        u = 2.0 - rho
        v = _mod_pi(t + _HALF_PI - phi)
        if t >= -_ZERO and u <= _ZERO and v <= _ZERO:
            return t, u, v
    return None


def _lprmslmrp(x, y, phi):  # 8.11
    xi, eta = x + math.sin(phi), y - 1.0 - math.cos(phi)
    rho, _ = _polar(xi, eta)
    if rho >= 2.0:
        u = 4.0 - math.sqrt(rho * rho - 4.0)
        if u <= _ZERO:
            t = _mod_pi(math.atan2((4.0 - u) * xi - 2.0 * eta, -2.0 * xi + (u - 4.0) * eta))
            v = _mod_pi(t - phi)
            if t >= -_ZERO and v >= -_ZERO:
                return t, u, v
    return None


_H = _HALF_PI
_ONE = lambda t, u, v: abs(t) + abs(u) + abs(v)  # noqa: E731
_TWO_U = lambda t, u, v: abs(t) + 2.0 * abs(u) + abs(v)  # noqa: E731
#: OMPL's groups in OMPL's order (CSC, CCC, CCCC, CCSC, CCSCC): (offset subtracted from the best
#: total to get the group's running bound, how a candidate's length is measured, members); a member
#: is (base formula, word, lengths from (t, u, v), backwards). The comparisons and sums mirror
#: OMPL's floating-point order so that ties between equally long words are broken the same way.
_RS_GROUPS = (
    (0.0, _ONE, ((_lpsplp, "LSL", lambda t, u, v: (t, u, v), False),
                 (_lpsprp, "LSR", lambda t, u, v: (t, u, v), False))),
    (0.0, _ONE, ((_lprml, "LRL", lambda t, u, v: (t, u, v), False),
                 (_lprml, "LRL", lambda t, u, v: (t, u, v), True))),
    (0.0, _TWO_U, ((_lprupluml, "LRLR", lambda t, u, v: (t, u, -u, v), False),
                   (_lprumlumrp, "LRLR", lambda t, u, v: (t, u, u, v), False))),
    (_H, _ONE, ((_lprmsmlm, "LRSL", lambda t, u, v: (t, -_H, u, v), False),
                (_lprmsmrm, "LRSR", lambda t, u, v: (t, -_H, u, v), False),
                (_lprmsmlm, "LRSL", lambda t, u, v: (t, -_H, u, v), True),
                (_lprmsmrm, "LRSR", lambda t, u, v: (t, -_H, u, v), True))),
    (math.pi, _ONE, ((_lprmslmrp, "LRSLR", lambda t, u, v: (t, -_H, u, -_H, v), False),)),
)
_SWAP = str.maketrans("LR", "RL")


def _stored_total(lengths) -> float:
    total = 0.0
    for v in tuple(lengths) + (0.0,) * (5 - len(lengths)):
        total += abs(v)
    return total


def reeds_shepp_word(x: float, y: float, phi: float) -> tuple[str, tuple[float, ...]]:
    """Shortest Reeds--Shepp word and its signed normalised lengths (negative: reverse)."""
    best_word, best_len, best_total = "", (), np.finfo(float).max
    xb = x * math.cos(phi) + y * math.sin(phi)
    yb = x * math.sin(phi) - y * math.cos(phi)
    for offset, measure, members in _RS_GROUPS:
        lmin = best_total - offset
        for fn, word, make, backwards in members:
            xx, yy = (xb, yb) if backwards else (x, y)
            for sx, sy, flip, swap in ((1, 1, False, False), (-1, 1, True, False), (1, -1, False, True),
                                       (-1, -1, True, True)):
                r = fn(sx * xx, sy * yy, phi if sx * sy > 0 else -phi)
                if r is None:
                    continue
                cand = measure(*r)
                if not lmin > cand:
                    continue
                lmin = cand
                lengths, w = make(*r), word
                if backwards:
                    lengths, w = lengths[::-1], w[::-1]
                if flip:
                    lengths = tuple(-v for v in lengths)
                if swap:
                    w = w.translate(_SWAP)
                best_word, best_len = w, tuple(lengths)
                best_total = _stored_total(best_len)
    return best_word, best_len


# ---------------------------------------------------------------------------------------------
# world coordinates
# ---------------------------------------------------------------------------------------------


def word_pieces(start, word: str, lengths, rho: float) -> list[Piece]:
    """The pieces of ``word`` with normalised ``lengths`` driven from pose ``start``."""
    out = []
    pose = (float(start[0]), float(start[1]), float(start[2]))
    for kind, ln in zip(word, lengths):
        if ln == 0.0:
            continue
        p = Piece(kind, pose, float(ln) * rho, rho)
        out.append(p)
        pose = p.end()
    return out


def shortest_pieces(s1, s2, rho: float, reverse: bool) -> list[Piece]:
    """The shortest Dubins (``reverse=False``) or Reeds--Shepp path from pose ``s1`` to ``s2``."""
    x1, y1, th1 = (float(v) for v in s1)
    x2, y2, th2 = (float(v) for v in s2)
    dx, dy = x2 - x1, y2 - y1
    if reverse:
        c, s = math.cos(th1), math.sin(th1)
        word, lengths = reeds_shepp_word((c * dx + s * dy) / rho, (-s * dx + c * dy) / rho, th2 - th1)
    else:
        d = math.hypot(dx, dy) / rho
        th = math.atan2(dy, dx)
        word, lengths = dubins_word(d, _mod2pi(th1 - th), _mod2pi(th2 - th))
    return word_pieces((x1, y1, th1), word, lengths, rho)


def pieces_end(pieces: list[Piece], start) -> tuple[float, float, float]:
    return pieces[-1].end() if pieces else tuple(float(v) for v in start)


def sample_pieces(pieces: list[Piece], max_step: float, max_angle: float) -> np.ndarray:
    """Poses ``(n, 3)`` along the pieces: ends of every piece exactly, arcs every ``max_angle`` rad
    (and ``max_step`` m), straights at their two ends only."""
    out = []
    for p in pieces:
        if p.kind == "S":
            n = 1
        else:
            ang = abs(p.length) / p.rho
            n = max(1, int(math.ceil(ang / max_angle)), int(math.ceil(abs(p.length) / max_step)))
        s = np.linspace(0.0, p.length, n + 1)
        q = p.at(s)
        out.append(q if not out else q[1:])
    return np.concatenate(out) if out else np.zeros((0, 3))
