"""Shortest Dubins paths between two poses (forward motion, turning radius ``rho``), obstacles ignored.

Dubins (1957) showed that the shortest curvature-bounded forward path between two poses is one of
six words (``LSL, RSR, LSR, RSL, RLR, LRL``); :mod:`hybridplan.geometry.steering` computes them
(Shkel & Lumelsky's closed forms, as OMPL does). The length is a lower bound of every path between
the poses whose curvature stays within ``1 / rho``, among obstacles or not.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .steering import Piece, sample_pieces, shortest_pieces

__all__ = ["DubinsPath", "dubins_path", "dubins_length"]


@dataclass(frozen=True)
class DubinsPath:
    """The shortest Dubins path between two poses: its pieces (arcs and segments) and radius."""

    pieces: tuple[Piece, ...]
    rho: float

    @property
    def word(self) -> str:
        return "".join(p.kind for p in self.pieces)

    @property
    def length(self) -> float:
        return float(sum(abs(p.length) for p in self.pieces))

    def sample(self, step: float) -> np.ndarray:
        """Poses ``(n, 3)`` (x, y, yaw) every ``step`` or closer along the path, both ends included."""
        if not self.pieces:
            return np.zeros((0, 3))
        return sample_pieces(list(self.pieces), step, step / self.rho)


def dubins_path(start, goal, rho: float) -> DubinsPath:
    """The shortest Dubins path from pose ``start`` ``(x, y, yaw)`` to pose ``goal``, radius ``rho > 0``."""
    return DubinsPath(tuple(shortest_pieces(start, goal, float(rho), reverse=False)), float(rho))


def dubins_length(start, goal, rho: float) -> float:
    """Length of the shortest Dubins path (a lower bound of every path with curvature <= 1 / rho)."""
    return dubins_path(start, goal, rho).length
