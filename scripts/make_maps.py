"""Generate the example occupancy-grid maps shipped in ``hybridplan/maps`` (deterministic).

Each map is a ROS map_server pair (``<name>.yaml`` + ``<name>.png``, occupied black, free 254) and a
scenario ``<name>.json`` that references it. Run from the repository root::

    python scripts/make_maps.py            # writes hybridplan/maps/
    python scripts/make_maps.py --check    # regenerates in memory and compares with the files

Maps
----
office
    42 m x 27 m at 0.05 m (840 x 540 cells): ten rooms off a central corridor (1 m doors), desks,
    a lobby. Bounds are the building's outer face, inside the grid's extent (origin (-1, -1)).
warehouse
    50 m x 40 m at 0.05 m (1000 x 800 cells): two blocks of racks (1.2 m deep, 3 m aisles) with a
    cross aisle, pillars on a 10 m grid, pallets at the loading dock.
field
    60 m x 60 m at 0.1 m (600 x 600 cells): seeded rocks (disks) and fallen logs (rotated
    rectangles) in open ground; no walls.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hybridplan.geometry.occupancy import OccupancyGrid  # noqa: E402
from hybridplan.io.maps import save_ros_map  # noqa: E402


class Canvas:
    """Rasterise shapes given in world metres onto a grid (row 0 = bottom)."""

    def __init__(self, width: float, height: float, res: float, origin=(0.0, 0.0)):
        self.res = res
        self.origin = origin
        self.occ = np.zeros((int(round(height / res)), int(round(width / res))), dtype=bool)
        ny, nx = self.occ.shape
        self.xc = origin[0] + (np.arange(nx) + 0.5) * res
        self.yc = origin[1] + (np.arange(ny) + 0.5) * res

    def _span(self, lo, hi, centres):
        return int(np.searchsorted(centres, lo)), int(np.searchsorted(centres, hi))

    def rect(self, x0, y0, x1, y1, value=True):
        """Cells whose centre lies in ``[x0, x1] x [y0, y1]``."""
        c0, c1 = self._span(min(x0, x1), max(x0, x1), self.xc)
        r0, r1 = self._span(min(y0, y1), max(y0, y1), self.yc)
        self.occ[r0:r1, c0:c1] = value

    def disk(self, cx, cy, r):
        c0, c1 = self._span(cx - r, cx + r, self.xc)
        r0, r1 = self._span(cy - r, cy + r, self.yc)
        X, Y = np.meshgrid(self.xc[c0:c1], self.yc[r0:r1])
        self.occ[r0:r1, c0:c1] |= (X - cx) ** 2 + (Y - cy) ** 2 <= r * r

    def box(self, cx, cy, length, width, angle):
        """A rotated rectangle (centre, sides, angle in radians)."""
        ext = 0.5 * math.hypot(length, width)
        c0, c1 = self._span(cx - ext, cx + ext, self.xc)
        r0, r1 = self._span(cy - ext, cy + ext, self.yc)
        X, Y = np.meshgrid(self.xc[c0:c1] - cx, self.yc[r0:r1] - cy)
        u = X * math.cos(angle) + Y * math.sin(angle)
        v = -X * math.sin(angle) + Y * math.cos(angle)
        self.occ[r0:r1, c0:c1] |= (np.abs(u) <= 0.5 * length) & (np.abs(v) <= 0.5 * width)

    def grid(self, name: str) -> OccupancyGrid:
        return OccupancyGrid(self.occ, self.res, self.origin, f"{name}.yaml")


def wall_with_doors(c: Canvas, x0, y0, x1, y1, t, doors):
    """An axis-aligned wall of thickness ``t`` from (x0, y0) to (x1, y1) with door gaps ``(centre, width)``."""
    c.rect(x0 - t / 2, y0 - t / 2, x1 + t / 2, y1 + t / 2)
    for centre, width in doors:
        if y0 == y1:  # horizontal wall: doors along x
            c.rect(centre - width / 2, y0 - t, centre + width / 2, y0 + t, value=False)
        else:
            c.rect(x0 - t, centre - width / 2, x0 + t, centre + width / 2, value=False)


def office():
    c = Canvas(42.0, 27.0, 0.05, (-1.0, -1.0))
    W, H, t = 40.0, 25.0, 0.2
    for x0, y0, x1, y1 in ((0, 0, W, 0), (0, H, W, H), (0, 0, 0, H), (W, 0, W, H)):
        wall_with_doors(c, x0, y0, x1, y1, t, [])
    # corridor between y = 11 and y = 14; rooms of 8 m below and above; the lobby is room 0 below
    doors_low = [(12.0, 1.0), (19.0, 1.0), (28.5, 1.0), (36.0, 1.0)]
    doors_high = [(4.0, 1.0), (13.5, 1.0), (20.0, 1.0), (26.0, 1.0), (35.0, 1.0)]
    wall_with_doors(c, 8.0, 11.0, W, 11.0, 0.15, doors_low)
    wall_with_doors(c, 0.0, 14.0, W, 14.0, 0.15, doors_high)
    for x in (8.0, 16.0, 24.0, 32.0):
        wall_with_doors(c, x, 0.0, x, 11.0, 0.15, [(2.0, 1.0)] if x == 16.0 else [])  # rooms 1-2 connect
        wall_with_doors(c, x, 14.0, x, H, 0.15, [])
    # lobby (x < 8, y < 11) opens onto the corridor; a reception desk and plants
    c.rect(2.5, 7.5, 5.5, 8.3)
    for x, y in ((1.0, 1.0), (7.0, 1.0), (1.0, 10.0)):
        c.disk(x, y, 0.35)
    # desks (1.6 x 0.8) in rows in every room, and a meeting table in two rooms
    for rx in (8.0, 16.0, 24.0, 32.0):
        for ry, (y_lo, y_hi) in ((0, (0.0, 11.0)), (1, (14.0, H))):
            if (rx, ry) in ((24.0, 1), (8.0, 0)):
                c.rect(rx + 2.5, y_lo + 4.0, rx + 5.5, y_lo + 6.5)  # meeting table
                continue
            for k, dy in enumerate((2.5, 5.5, 8.5)):
                yy = y_lo + dy if ry == 0 else y_hi - dy
                c.rect(rx + 1.5, yy - 0.4, rx + 3.1, yy + 0.4)
                c.rect(rx + 4.9, yy - 0.4, rx + 6.5, yy + 0.4)
    for x in (2.0, 6.0):  # rooms above the lobby: cabinets along the wall
        c.rect(x - 1.0, H - 0.8, x + 1.0, H - 0.2)
    for x in (10.0, 20.0, 30.0):  # a few corridor pillars
        c.rect(x - 0.2, 12.3, x + 0.2, 12.7)
    scen = {
        "name": "office",
        "description": "office floor: ten rooms off a corridor, 1 m doors, desks; 0.05 m grid",
        "bounds": [0.0, 0.0, W, H],
        "start": [3.5, 4.0],
        "goal": [36.0, 20.0],
        "obstacles": [{"type": "occupancy_grid", "map": "office.yaml"}],
        "clearance": 0.25,
        "max_curvature": None,
    }
    return c.grid("office"), scen


def warehouse():
    c = Canvas(50.0, 40.0, 0.05)
    W, H, t = 50.0, 40.0, 0.3
    wall_with_doors(c, 0, 0, W, 0, t, [(8.0, 4.0), (16.0, 4.0)])  # dock doors (closed off by bounds)
    wall_with_doors(c, 0, H, W, H, t, [])
    wall_with_doors(c, 0, 0, 0, H, t, [])
    wall_with_doors(c, W, 0, W, H, t, [])
    # racks: 1.2 m deep, 3 m aisles, two blocks along x with a 4 m cross aisle at x in [24, 28]
    y = 12.0
    while y + 1.2 <= H - 2.0:
        c.rect(4.0, y, 24.0, y + 1.2)
        c.rect(28.0, y, 46.0, y + 1.2)
        y += 1.2 + 3.0
    # pillars on a 10 m grid (where they do not sit in a rack)
    for px in (10.0, 20.0, 30.0, 40.0):
        for py in (5.0, 10.0):
            c.rect(px - 0.2, py - 0.2, px + 0.2, py + 0.2)
    # pallets at the dock: seeded, kept off the lanes at x = 8 and 16
    rng = np.random.default_rng(11)
    for _ in range(40):
        px, py = rng.uniform(2.0, 48.0), rng.uniform(2.0, 9.0)
        if abs(px - 8.0) < 2.5 or abs(px - 16.0) < 2.5 or abs(px - 26.0) < 3.0:
            continue
        c.rect(px - 0.6, py - 0.5, px + 0.6, py + 0.5)
    scen = {
        "name": "warehouse",
        "description": "warehouse: rack blocks with 3 m aisles, cross aisle, pillars, dock pallets; 0.05 m grid",
        "bounds": [0.0, 0.0, W, H],
        "start": [8.0, 2.0],
        "goal": [40.0, 35.4],
        "obstacles": [{"type": "occupancy_grid", "map": "warehouse.yaml"}],
        "clearance": 0.4,
        "max_curvature": None,
    }
    return c.grid("warehouse"), scen


def field():
    c = Canvas(60.0, 60.0, 0.1)
    rng = np.random.default_rng(5)
    start, goal = np.array([3.0, 3.0]), np.array([57.0, 57.0])
    placed = 0
    while placed < 140:
        x, y = rng.uniform(0.0, 60.0, 2)
        if min(np.hypot(*(np.array([x, y]) - start)), np.hypot(*(np.array([x, y]) - goal))) < 5.0:
            continue
        if rng.random() < 0.75:
            c.disk(x, y, rng.uniform(0.3, 1.6))
        else:
            c.box(x, y, rng.uniform(2.0, 6.0), rng.uniform(0.3, 0.7), rng.uniform(0.0, math.pi))
        placed += 1
    scen = {
        "name": "field",
        "description": "cluttered field: 140 seeded rocks and logs in open ground; 0.1 m grid",
        "bounds": [0.0, 0.0, 60.0, 60.0],
        "start": start.tolist(),
        "goal": goal.tolist(),
        "obstacles": [{"type": "occupancy_grid", "map": "field.yaml"}],
        "clearance": 0.3,
        "max_curvature": None,
    }
    return c.grid("field"), scen


MAPS = {"office": office, "warehouse": warehouse, "field": field}


def reachable(grid: OccupancyGrid, scen: dict) -> bool:
    """Whether start and goal are joined through cells at least the clearance (+ a cell) from the map."""
    from scipy.ndimage import distance_transform_edt, label

    free = distance_transform_edt(~grid.occupied) * grid.resolution >= scen["clearance"] + grid.resolution
    lab, _ = label(free)
    (rs, cs), (rg, cg) = (grid.cell_index(np.asarray(scen[k])) for k in ("start", "goal"))
    return bool(lab[rs, cs] and lab[rs, cs] == lab[rg, cg])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "hybridplan" / "maps")
    ap.add_argument("--check", action="store_true", help="compare with the files instead of writing")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    ok = True
    for name, make in MAPS.items():
        grid, scen = make()
        if not reachable(grid, scen):
            raise SystemExit(f"{name}: start and goal are not connected at clearance {scen['clearance']}")
        if args.check:
            from hybridplan.io.maps import load_ros_map

            same = load_ros_map(args.out / f"{name}.yaml") == grid
            same &= json.loads((args.out / f"{name}.json").read_text()) == scen
            ok &= same
            print(f"{name}: {'up to date' if same else 'DIFFERS'}")
            continue
        save_ros_map(grid, args.out / f"{name}.yaml", image_format="png")
        (args.out / f"{name}.json").write_text(json.dumps(scen, indent=2) + "\n")
        size = sum((args.out / f"{name}{ext}").stat().st_size for ext in (".png", ".yaml", ".json"))
        print(f"{name}: {grid.shape[1]} x {grid.shape[0]} cells at {grid.resolution} m, {size / 1024:.1f} KiB")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
