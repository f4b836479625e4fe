"""Occupancy-grid obstacles against independent brute-force geometry written here.

Covers :mod:`hybridplan.geometry.occupancy` (exact distances), :mod:`hybridplan.geometry.distance_field`
(the smooth field), :mod:`hybridplan.io.maps` (map files), :mod:`hybridplan.datasets.example_maps` (example maps).

The references below never use the KD-tree / boundary-cell machinery of the occupancy grid: they
measure every occupied square directly (and, inside, every free square and the region outside the
grid), and segment distances by golden-section minimisation of the convex point-to-square distance.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import hybridplan as hp
from hybridplan.errors import ScenarioError
from hybridplan.datasets.example_maps import example_map_names, load_example
from hybridplan.geometry.distance_field import SMOOTH_CUBIC_ERROR, SMOOTH_LINEAR_ERROR
from hybridplan.geometry.occupancy import OccupancyGrid, rasterize
from hybridplan.io.movingai import load_movingai_scen
from hybridplan.io.maps import (load_map, load_movingai_map, load_ros_map, parse_map_yaml, read_pgm,
                                 save_ros_map)
from hybridplan.io import scenario_from_dict
from hybridplan.scenario import Scenario
from hybridplan.world import Circle, Polygon, World

# --------------------------------------------------------------------------------------------
# independent references


def squares_of(occ, res, origin):
    """Centres (k, 2) of the True cells of ``occ`` (row 0 = bottom)."""
    i, j = np.nonzero(occ)
    return np.stack([origin[0] + (j + 0.5) * res, origin[1] + (i + 0.5) * res], axis=1)


def point_squares(p, centres, h):
    """(m, k) distances from points (m, 2) to closed squares (k centres, half side h)."""
    dx = np.maximum(np.abs(p[:, None, 0] - centres[None, :, 0]) - h, 0.0)
    dy = np.maximum(np.abs(p[:, None, 1] - centres[None, :, 1]) - h, 0.0)
    return np.sqrt(dx * dx + dy * dy)


def ref_sd(p, occ, res, origin):
    """Brute-force signed distance to the union of occupied squares (outside the grid is free)."""
    p = np.asarray(p, float).reshape(-1, 2)
    h = res / 2
    occ_c = squares_of(occ, res, origin)
    free_c = squares_of(~occ, res, origin)
    d_occ = point_squares(p, occ_c, h).min(axis=1)
    x0, y0 = origin
    x1, y1 = x0 + occ.shape[1] * res, y0 + occ.shape[0] * res
    # distance to the outside of the grid rectangle (free), for points inside it
    d_out = np.minimum(np.minimum(p[:, 0] - x0, x1 - p[:, 0]), np.minimum(p[:, 1] - y0, y1 - p[:, 1]))
    d_free = np.minimum(point_squares(p, free_c, h).min(axis=1, initial=np.inf), np.maximum(d_out, 0.0))
    inside = d_occ <= 1e-12  # rounding: a point on an edge shared by two occupied squares is inside
    return np.where(inside, -d_free, d_occ)


def ref_segment_square(a, b, centres, h, iters=80):
    """min over the segment of the point-to-square distance, per (segment, square) pair; golden section.

    a, b (m, 2); centres (k, 2) -> (m, k). The distance from a point moving along a line to a convex
    set is convex in the parameter, so golden-section search converges to the minimum.
    """
    g = (math.sqrt(5) - 1) / 2
    lo = np.zeros((len(a), len(centres)))
    hi = np.ones_like(lo)

    def f(t):
        p = a[:, None, :] + t[..., None] * (b - a)[:, None, :]
        dx = np.maximum(np.abs(p[..., 0] - centres[None, :, 0]) - h, 0.0)
        dy = np.maximum(np.abs(p[..., 1] - centres[None, :, 1]) - h, 0.0)
        return np.sqrt(dx * dx + dy * dy)

    for _ in range(iters):
        t1 = hi - g * (hi - lo)
        t2 = lo + g * (hi - lo)
        left = f(t1) <= f(t2)
        hi = np.where(left, t2, hi)
        lo = np.where(left, lo, t1)
    return np.minimum(np.minimum(f(lo), f(hi)), np.minimum(f(np.zeros_like(lo)), f(np.ones_like(lo))))


def random_grid(rng, ny=11, nx=14, p=0.35):
    occ = rng.random((ny, nx)) < p
    occ[rng.integers(ny), :] = False  # some structure: a free row and a solid block
    occ[2:5, 3:7] = True
    return occ


# --------------------------------------------------------------------------------------------
# file formats


def test_ros_yaml_pgm_round_trip_honours_origin_and_resolution(tmp_path):
    occ = np.zeros((6, 9), dtype=bool)
    occ[1, 7] = True  # row 1 from the bottom, column 7
    occ[4, 0:3] = True
    grid = OccupancyGrid(occ, 0.05, (-2.0, 3.5))
    img = save_ros_map(grid, tmp_path / "m.yaml")
    assert img.name == "m.pgm"
    pixels, maxval = read_pgm(img)
    assert pixels.shape == (6, 9) and maxval == 255
    assert pixels[6 - 1 - 1, 7] == 0  # image rows run top-down: cell row 1 is image row 4
    back = load_ros_map(tmp_path / "m.yaml")
    assert back == grid
    assert back.resolution == 0.05 and back.origin == (-2.0, 3.5)
    # the known cell (1, 7) spans x in [-2 + 7*0.05, -2 + 8*0.05], y in [3.5 + 0.05, 3.5 + 0.1]
    centre = np.array([-2.0 + 7.5 * 0.05, 3.5 + 1.5 * 0.05])
    assert back.is_occupied(centre)
    assert back.signed_distance(centre) == pytest.approx(-0.025)
    assert back.signed_distance(centre + [0.025 + 0.1, 0.0]) == pytest.approx(0.1)
    assert not back.is_occupied(centre + [0.05, 0.0])
    assert back.extent == pytest.approx((-2.0, 3.5, -2.0 + 9 * 0.05, 3.5 + 6 * 0.05))
    # PNG variant (read through Pillow)
    save_ros_map(grid, tmp_path / "p.yaml", image_format="png")
    assert load_ros_map(tmp_path / "p.yaml") == grid


def test_ros_trinary_negate_unknown_and_ascii_pgm(tmp_path):
    # P2 (ASCII) with a comment; 0 = occupied, 254 = free, 205 = unknown (counted as occupied)
    (tmp_path / "a.pgm").write_text("P2\n# made by hand\n3 2\n255\n0 254 205\n254 254 254\n")
    (tmp_path / "a.yaml").write_text(
        "image: a.pgm  # comment\nresolution: 0.5\norigin: [1.0, 2.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    g = load_ros_map(tmp_path / "a.yaml")
    # the image's top row is the grid's row 1
    assert g.occupied.tolist() == [[False, False, False], [True, False, True]]
    assert g.is_occupied(np.array([1.25, 2.75])) and not g.is_occupied(np.array([1.25, 2.25]))
    (tmp_path / "n.yaml").write_text("image: a.pgm\nresolution: 0.5\norigin: [1.0, 2.0, 0.0]\nnegate: 1\n")
    gn = load_ros_map(tmp_path / "n.yaml")
    # negated: 254 is occupied, 0 is free, 205 is p = 0.80 -> occupied
    assert gn.occupied.tolist() == [[True, True, True], [False, True, True]]
    # raw mode: values are percentages
    (tmp_path / "r.pgm").write_text("P2\n3 1\n255\n0 100 255\n")
    (tmp_path / "r.yaml").write_text("image: r.pgm\nresolution: 1\norigin: [0, 0, 0]\nmode: raw\n")
    assert load_ros_map(tmp_path / "r.yaml").occupied.tolist() == [[False, True, True]]


def test_movingai_map_and_scen(tmp_path):
    (tmp_path / "tiny.map").write_text(
        "type octile\nheight 4\nwidth 5\nmap\n"
        ".....\n"
        ".@@T.\n"
        ".W.S.\n"
        "G....\n"
    )
    g = load_movingai_map(tmp_path / "tiny.map")
    assert g.shape == (4, 5) and g.resolution == 1.0 and g.origin == (0.0, 0.0)
    # MovingAI (x, y) with y down the file -> world (x + 0.5, H - y - 0.5)
    blocked = {(1, 1), (2, 1), (3, 1), (1, 2)}
    for y in range(4):
        for x in range(5):
            assert bool(g.is_occupied(np.array([x + 0.5, 4 - y - 0.5]))) == ((x, y) in blocked), (x, y)
    (tmp_path / "tiny.map.scen").write_text(
        "version 1\n"
        "0\ttiny.map\t5\t4\t0\t0\t4\t3\t5.82842712\n"
        "1\ttiny.map\t5\t4\t0\t3\t4\t0\t5.82842712\n"
    )
    qs = load_movingai_scen(tmp_path / "tiny.map.scen")
    assert len(qs) == 2
    q = qs[0]
    assert q.bucket == 0 and q.optimal_length == pytest.approx(5.82842712) and q.map_name == "tiny.map"
    assert q.scenario.start == (0.5, 3.5) and q.scenario.goal == (4.5, 0.5)
    assert q.scenario.world.bounds == (0.0, 0.0, 5.0, 4.0)
    assert qs[1].scenario.start == (0.5, 0.5)
    # the scenario is usable and its map is the same grid
    assert q.scenario.world.obstacles[0] == g
    assert load_map(tmp_path / "tiny.map") == g
    # a query on a blocked cell is rejected by the scenario's validation
    (tmp_path / "bad.scen").write_text("version 1\n0 tiny.map 5 4 1 1 4 3 4.0\n")
    with pytest.raises(ScenarioError, match="start"):
        load_movingai_scen(tmp_path / "bad.scen")
    (tmp_path / "bad2.scen").write_text("version 1\n0 tiny.map 6 4 0 0 4 3 4.0\n")
    with pytest.raises(ScenarioError):
        load_movingai_scen(tmp_path / "bad2.scen")


def test_map_images_through_pillow(tmp_path):
    """16-bit PGM, colour and transparent PNGs, and the compact PGM/PNG files save_ros_map writes."""
    from PIL import Image

    yaml = "image: {}\nresolution: 1\norigin: [0, 0, 0]\nmode: {}\n"
    # 16-bit binary PGM: 0 occupied, 65535 free, 52000 (p = 0.207) unknown
    (tmp_path / "d.pgm").write_bytes(b"P5\n3 1\n65535\n" + np.array([0, 65535, 52000], ">u2").tobytes())
    (tmp_path / "d.yaml").write_text(yaml.format("d.pgm", "trinary"))
    assert load_ros_map(tmp_path / "d.yaml").occupied.tolist() == [[True, False, True]]
    img, maxval = read_pgm(tmp_path / "d.pgm")
    assert maxval == 65535 and img.tolist() == [[0, 65535, 52000]]
    # RGBA PNG: channels averaged; in scale mode a transparent pixel is unknown (occupied)
    rgba = np.array([[[0, 0, 0, 255], [254, 254, 254, 255], [254, 254, 254, 0], [200, 250, 250, 255]]], np.uint8)
    Image.fromarray(rgba, "RGBA").save(tmp_path / "c.png")
    (tmp_path / "c.yaml").write_text(yaml.format("c.png", "trinary"))
    assert load_ros_map(tmp_path / "c.yaml").occupied.tolist() == [[True, False, False, False]]
    (tmp_path / "s.yaml").write_text(yaml.format("c.png", "scale"))
    assert load_ros_map(tmp_path / "s.yaml").occupied.tolist() == [[True, False, True, False]]
    # a file that is no image names the image key
    (tmp_path / "x.png").write_bytes(b"not a png")
    (tmp_path / "x.yaml").write_text(yaml.format("x.png", "trinary"))
    with pytest.raises(ScenarioError, match="map.image"):
        load_ros_map(tmp_path / "x.yaml")
    # what save_ros_map writes: binary PGM and 8-bit grey PNG
    grid = OccupancyGrid(np.eye(3, dtype=bool), 0.5)
    save_ros_map(grid, tmp_path / "w.yaml")
    assert (tmp_path / "w.pgm").read_bytes().startswith(b"P5")
    save_ros_map(grid, tmp_path / "w.yaml", image_format="png")
    with Image.open(tmp_path / "w.png") as im:
        assert im.mode == "L" and np.asarray(im).tolist() == [[254, 254, 0], [254, 0, 254], [0, 254, 254]]


def test_parse_map_yaml():
    """PyYAML with map_server's reading of numbers; bad documents name the key and the line."""
    d = parse_map_yaml("image: m.pgm  # comment\nresolution: 5e-2\norigin: [-1, 2.5, 0]\nnegate: 0\n", "k")
    assert d == {"image": "m.pgm", "resolution": 0.05, "origin": [-1, 2.5, 0], "negate": 0}
    assert parse_map_yaml("") == {}
    with pytest.raises(ScenarioError) as e:
        parse_map_yaml("image: a.pgm\nresolution: [1, 2\n", "obstacles[0].map")
    assert e.value.field == "obstacles[0].map" and "line" in str(e.value)
    with pytest.raises(ScenarioError) as e:
        parse_map_yaml("- a\n- b\n", "m")
    assert e.value.field == "m"


# --------------------------------------------------------------------------------------------
# exact distances


def _grid_and_probes(seed, margin, pad):
    """A random grid and probe points: uniform within ``margin`` of its extent, and points exactly
    on cell corners and edges up to ``pad`` cells outside it."""
    rng = np.random.default_rng(seed)
    occ = random_grid(rng)
    res, origin = 0.3, (-1.2, 0.7)
    g = OccupancyGrid(occ, res, origin)
    x0, y0, x1, y1 = g.extent
    pts = rng.uniform([x0 - margin, y0 - margin], [x1 + margin, y1 + margin], size=(4000, 2))
    cx = x0 + res * rng.integers(-pad, occ.shape[1] + 1 + pad, 300)
    cy = y0 + res * rng.integers(-pad, occ.shape[0] + 1 + pad, 300)
    pts = np.concatenate([pts, np.stack([cx, cy], 1), np.stack([cx, cy + 0.5 * res], 1)])
    return rng, occ, res, origin, g, pts


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_signed_distance_matches_brute_force(seed):
    rng, occ, res, origin, g, pts = _grid_and_probes(seed, 2, 0)
    x0, y0, x1, y1 = g.extent
    got = g.signed_distance(pts)
    want = ref_sd(pts, occ, res, origin)
    np.testing.assert_allclose(got, want, atol=1e-12)
    assert (want < 0).sum() > 100 and (want > 0).sum() > 100  # both signs are exercised
    # shapes: (..., 2) -> (...)
    assert g.signed_distance(pts[:12].reshape(3, 4, 2)).shape == (3, 4)
    assert np.ndim(g.signed_distance(pts[0])) == 0
    # depth is the largest inner distance (>= res / 2); the solid 3 x 4 block gives at least 1.5 cells
    centres = squares_of(occ, res, origin)
    assert g.depth >= -ref_sd(centres, occ, res, origin).min() - 1e-12
    assert g.depth >= -want.min() - res / (2 * math.sqrt(2)) - 1e-12
    assert g.depth <= -ref_sd(rng.uniform([x0, y0], [x1, y1], size=(2000, 2)), occ, res, origin).min() + res
    assert g.depth >= 1.5 * res - 1e-12


@pytest.mark.parametrize("seed", [0, 1])
def test_distance_bounds_bracket_the_exact_distance(seed):
    # the table bounds that let the segment distance skip pieces: proved, and within ~2 cells
    from hybridplan.geometry.distance_field import distance_bounds

    rng, occ, res, origin, g, pts = _grid_and_probes(seed, 3, 2)
    x0, y0, x1, y1 = g.extent
    lo, hi = distance_bounds(g, pts)
    want = ref_sd(pts, occ, res, origin)
    assert np.all(lo <= want + 1e-12) and np.all(want <= hi + 1e-12)
    # outside the cells (where the segment distance uses them) they are within two cells
    near = np.all((pts >= [x0 - res, y0 - res]) & (pts <= [x1 + res, y1 + res]), axis=1) & (want > 0)
    assert near.sum() > 500 and np.all((hi - lo)[near] <= 2.0 * res)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_depth_is_the_maximum_over_the_half_cell_lattice(seed):
    # the pruned search gives exactly the maximum of the exact inner distance over the half-cell
    # lattice of every occupied cell (measured here by brute force)
    rng = np.random.default_rng(seed)
    occ = random_grid(rng, 12, 15, 0.5)
    occ[6:11, 2:9] = True
    res, origin = 0.25, (0.4, -0.3)
    g = OccupancyGrid(occ, res, origin)
    h = res / 2
    centres = squares_of(occ, res, origin)
    lattice = (centres[:, None, :] + h * np.array([[i, j] for i in (-1, 0, 1) for j in (-1, 0, 1)])).reshape(-1, 2)
    assert g.depth == pytest.approx(max(h, float(-ref_sd(lattice, occ, res, origin).min())), abs=1e-12)


def test_grid_rectangles_cover_exactly_the_boundary_cells():
    from hybridplan.geometry.squares import grid_rectangles

    rng = np.random.default_rng(4)
    occ = random_grid(rng, 30, 40, 0.4)
    occ[5:20, 10:35] = True
    res, origin = 0.2, (1.0, -2.0)
    g = OccupancyGrid(occ, res, origin)
    c, half = grid_rectangles(g, max_cells=5)
    assert np.all(half > 0) and np.all(half <= 2.5 * res + 1e-12)
    cover = np.zeros(occ.shape, dtype=int)
    for (x, y), (hx, hy) in zip(c, half):
        j0, j1 = round((x - hx - origin[0]) / res), round((x + hx - origin[0]) / res)
        i0, i1 = round((y - hy - origin[1]) / res), round((y + hy - origin[1]) / res)
        cover[i0:i1, j0:j1] += 1
    pad = np.pad(occ, 1)
    boundary = occ & ~(pad[:-2, 1:-1] & pad[2:, 1:-1] & pad[1:-1, :-2] & pad[1:-1, 2:])
    # each boundary cell in exactly one rectangle, nothing else covered (all rectangles occupied)
    np.testing.assert_array_equal(cover, boundary.astype(int))
    assert len(c) < boundary.sum()


def test_segment_distance_hand_case():
    occ = np.zeros((3, 3), dtype=bool)
    occ[1, 1] = True  # the unit square [1, 2] x [1, 2]
    g = OccupancyGrid(occ, 1.0)
    a = np.array([[3.0, 0.0], [2.5, 3.0], [0.0, 0.0], [0.0, 1.5], [1.5, -1.0], [2.0, 3.0]])
    b = np.array([[3.0, 4.0], [3.0, 2.5], [0.5, 0.2], [4.0, 1.5], [1.5, 1.0], [3.0, 2.0]])
    d = g.segment_distance(a, b)
    assert d[0] == pytest.approx(1.0)  # parallel to the right side
    # corner (2, 2) to the line x + y = 5.5 through (2.5, 3) and (3, 2.5): (5.5 - 4) / sqrt(2)
    assert d[1] == pytest.approx(1.5 / math.sqrt(2))
    assert d[2] == pytest.approx(math.hypot(0.5, 0.8))  # end (0.5, 0.2) to the corner (1, 1)
    assert d[3] == pytest.approx(-0.5)  # passes through the cell's centre (a sample lands there)
    assert d[4] == 0.0  # ends on the bottom edge: it touches the closed cell (contact, not collision)
    assert d[5] == pytest.approx(1.0 / math.sqrt(2))  # x + y = 5 passes 1/sqrt2 from the corner (2, 2)
    # the same segments reversed give the same values
    np.testing.assert_allclose(g.segment_distance(b, a)[[0, 1, 2, 5]], d[[0, 1, 2, 5]])


@pytest.mark.parametrize("seed", [0, pytest.param(1, marks=pytest.mark.slow)])  # dense references: a second each
def test_segment_distance_exact_and_consistent_with_dense_sampling(seed):
    rng = np.random.default_rng(seed)
    occ = random_grid(rng, 9, 12, 0.25)
    res, origin = 0.5, (0.3, -0.4)
    g = OccupancyGrid(occ, res, origin)
    x0, y0, x1, y1 = g.extent
    a = rng.uniform([x0 - 1, y0 - 1], [x1 + 1, y1 + 1], size=(150, 2))
    b = a + rng.normal(0.0, 1.5, size=(150, 2))
    b[:10] = a[:10]  # degenerate segments: the point distance
    b[10:20, 1] = a[10:20, 1]  # horizontal
    b[20:30, 0] = a[20:30, 0]  # vertical
    b[30:40] = a[30:40] + rng.normal(0.0, 12.0, size=(10, 2))  # long
    got = g.segment_distance(a, b)
    # independent exact value where the segment is clear
    ref = ref_segment_square(a, b, squares_of(occ, res, origin), res / 2).min(axis=1)
    t = np.linspace(0.0, 1.0, 801)
    dense = ref_sd((a[:, None] + t[:, None] * (b - a)[:, None]).reshape(-1, 2), occ, res, origin).reshape(len(a), -1)
    clear = ref > 1e-9
    np.testing.assert_allclose(got[clear], ref[clear], atol=1e-9)
    # dense samples give an upper bound: the exact minimum can only be lower
    assert np.all(got[clear] <= dense.min(axis=1)[clear] + 1e-12)
    assert np.all(got[clear] >= dense.min(axis=1)[clear] - 1.5 * 12.0 * 2 / 800)  # sample spacing
    # the sign is exact: negative exactly where the segment meets a cell
    assert np.all(got[~clear] < 0)
    assert np.all(got[dense.min(axis=1) < 0] < 0)
    assert clear.sum() > 30 and (~clear).sum() > 30
    np.testing.assert_allclose(got[:10], g.signed_distance(a[:10]), atol=1e-12)
    # broadcasting and world integration
    w = World((x0 - 2, y0 - 2, x1 + 2, y1 + 2), (g,))
    np.testing.assert_allclose(w.segment_clearance(a, b), got)
    assert w.polyline_clearance(a[:5]) == pytest.approx(float(np.min(g.segment_distance(a[:4], a[1:5]))))


@pytest.mark.parametrize("seed", [0, 1])
def test_segments_clear_gives_the_measured_answer(seed):
    # the threshold test the lattice search uses: bounds where they settle it, else the exact distance
    from hybridplan.geometry.distance_field import segments_clear

    rng = np.random.default_rng(seed)
    occ = random_grid(rng, 20, 25, 0.2)
    res, origin = 0.2, (0.5, -1.0)
    g = OccupancyGrid(occ, res, origin)
    x0, y0, x1, y1 = g.extent
    a = rng.uniform([x0 - 1, y0 - 1], [x1 + 1, y1 + 1], size=(3000, 2))
    b = a + rng.normal(0.0, 1.0, size=(3000, 2)) * rng.choice([0.05, 0.5, 3.0], size=(3000, 1))
    need = rng.choice([-0.05, 0.0, 0.02, 0.1, 0.3, 0.6], size=3000)
    d = g.segment_distance(a, b)
    np.testing.assert_array_equal(segments_clear(g, a, b, need), d >= need)
    # with a positive floor, segments meeting the cells read 0 (below it), the others exactly
    f = g.segment_distance(a, b, floor=0.1)
    np.testing.assert_array_equal(f[d > 0], d[d > 0])
    assert np.all(f[d <= 0] == 0.0)
    # with groups each group's least value is exact and no value is below it
    grp = rng.integers(0, 300, size=3000)
    gv = g.segment_distance(a, b, groups=grp)
    least = np.full(300, np.inf)
    np.minimum.at(least, grp, d)
    got = np.full(300, np.inf)
    np.minimum.at(got, grp, gv)
    np.testing.assert_array_equal(got, least)
    assert np.all(gv >= least[grp])


def test_smooth_field_error_bound_and_casadi_layout():
    rng = np.random.default_rng(3)
    occ = random_grid(rng, 30, 40, 0.15)
    res = 0.1
    g = OccupancyGrid(occ, res, (2.0, -1.0))
    bounds = (1.5, -1.5, 6.5, 2.5)
    xs, ys, values = g.field(bounds)
    assert values.shape == (len(xs), len(ys))
    assert np.allclose(np.diff(xs), res) and np.allclose(np.diff(ys), res)
    assert xs[0] <= bounds[0] and xs[-1] >= bounds[2] and ys[0] <= bounds[1] and ys[-1] >= bounds[3]
    # at the cell centres: within (sqrt2 - 1)/2 cells, an upper bound outside and a lower bound inside
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    exact = g.signed_distance(np.stack([X, Y], -1))
    assert np.all(np.abs(values - exact) <= (math.sqrt(2) - 1) / 2 * res + 1e-12)
    pts = rng.uniform(bounds[:2], bounds[2:], size=(20000, 2))
    e = g.signed_distance(pts)
    lin = g.smooth_distance(pts, bounds, method="linear")
    cub = g.smooth_distance(pts, bounds)
    assert np.max(np.abs(lin - e)) <= SMOOTH_LINEAR_ERROR * res
    assert np.max(np.abs(cub - e)) <= SMOOTH_CUBIC_ERROR * res
    casadi = pytest.importorskip("casadi")
    f = casadi.interpolant("sdf", "bspline", [xs, ys], values.ravel(order="F"))
    k = rng.integers(0, len(xs), 20), rng.integers(0, len(ys), 20)
    got = np.array([float(f([xs[i], ys[j]])) for i, j in zip(*k)])
    np.testing.assert_allclose(got, values[k], atol=1e-6)


def test_rasterised_circles_track_the_circle_world():
    bounds = (0.0, 0.0, 10.0, 8.0)
    circles = World(bounds, (Circle((3.0, 4.0), 1.0), Circle((7.0, 2.5), 1.5), Circle((7.5, 6.5), 0.6)))
    rng = np.random.default_rng(0)
    pts = rng.uniform(bounds[:2], bounds[2:], size=(5000, 2))
    want = circles.clearance(pts)
    for res in (0.2, 0.05):
        grid = rasterize(circles.clearance, bounds, res)
        gw = World(bounds, (grid,))
        got = gw.clearance(pts)
        # conservative rasterisation: sd_circle - res sqrt2 <= sd_grid <= sd_circle
        assert np.all(got <= want + 1e-12)
        assert np.all(got >= want - res * math.sqrt(2) - 1e-12)
        # the sampled field follows too
        sm = grid.smooth_distance(pts, bounds)
        assert np.max(np.abs(sm - got)) <= SMOOTH_CUBIC_ERROR * res


def test_world_mixes_grids_circles_polygons_and_hashes():
    occ = np.zeros((10, 10), dtype=bool)
    occ[4:6, 4:6] = True
    g = OccupancyGrid(occ, 0.5, (0.0, 0.0), source="g.yaml")
    c = Circle((1.0, 1.0), 0.5)
    p = Polygon(((4.0, 0.5), (4.5, 0.5), (4.5, 1.0)))
    w = World((0.0, 0.0, 5.0, 5.0), (c, g, p))
    pts = np.array([[2.5, 2.5], [1.0, 1.0], [4.3, 0.6], [0.0, 5.0]])
    sd = w.signed_distances(pts)
    assert sd.shape == (4, 3)
    np.testing.assert_allclose(sd[:, 1], ref_sd(pts, occ, 0.5, (0.0, 0.0)))
    np.testing.assert_allclose(sd[:, 0], c.signed_distance(pts))
    np.testing.assert_allclose(w.clearance(pts), sd.min(axis=1))
    np.testing.assert_allclose(w.depths, [0.5, 0.5, p.depth])
    assert w.grids == (g,) and len(w.polygons) == 1 and w.circles.shape == (1, 3)
    assert w.to_dicts()[1] == {"type": "occupancy_grid", "map": "g.yaml"}
    seg = w.segment_clearance(np.array([0.0, 2.6]), np.array([5.0, 2.6]))
    assert seg < 0  # crosses the grid's block
    g2 = OccupancyGrid(occ.copy(), 0.5, (0.0, 0.0), source="other.yaml")
    assert g2 == g and hash(g2) == hash(g)
    assert OccupancyGrid(~occ, 0.5) != g
    assert hash(World((0.0, 0.0, 5.0, 5.0), (c, g2, p))) == hash(w)
    with pytest.raises(ValueError):
        g.occupied[0, 0] = True  # read-only


# --------------------------------------------------------------------------------------------
# scenarios and planning


def _write_grid_scenario(folder: Path) -> Path:
    res = 0.1
    occ = np.zeros((60, 100), dtype=bool)  # 10 m x 6 m, origin (-1, -0.5)
    occ[25:60, 40:43] = True  # a wall hanging from the top: the path must dip below x in [3, 3.3]
    (folder / "maps").mkdir()
    save_ros_map(OccupancyGrid(occ, res, (-1.0, -0.5)), folder / "maps" / "wall.yaml")
    scen = {
        "name": "wall",
        "bounds": [-1.0, -0.5, 9.0, 5.5],
        "start": [0.5, 4.0],
        "goal": [7.5, 4.0],
        "obstacles": [{"type": "occupancy_grid", "map": "maps/wall.yaml"},
                      {"type": "circle", "center": [6.5, 1.5], "radius": 0.5}],
        "clearance": 0.15,
    }
    path = folder / "scen.json"
    path.write_text(json.dumps(scen))
    return path


def test_scenario_with_grid_loads_round_trips_and_plans(tmp_path):
    path = _write_grid_scenario(tmp_path)
    scen = hp.load_scenario(path)
    grid = scen.world.obstacles[0]
    assert isinstance(grid, OccupancyGrid) and grid.source == "maps/wall.yaml"
    d = scen.to_dict()["obstacles"][0]
    assert d["type"] == "occupancy_grid" and d["map"] == "maps/wall.yaml"  # the path as written
    assert Path(d["resolved_map"]) == (tmp_path / "maps" / "wall.yaml").resolve()
    again = scenario_from_dict(scen.to_dict(), base_dir=tmp_path)
    assert again == scen and again.to_dict() == scen.to_dict()
    # without a folder, the resolved path is used (e.g. a dict sent to a worker process)
    assert scenario_from_dict(scen.to_dict()) == scen
    saved = tmp_path / "copy.json"
    hp.save_scenario(scen, saved)
    assert hp.load_scenario(saved) == scen
    # independent description of the occupied squares, from the image file itself
    pixels, _ = read_pgm(tmp_path / "maps" / "wall.pgm")
    occ = (pixels == 0)[::-1]
    centres = squares_of(occ, 0.1, (-1.0, -0.5))
    res = hp.plan(scen, method="pso", seed=0, options={"margin": 0.1})
    assert res.path.shape[1] == 2 and len(res.path) >= 200
    assert res.feasible, res.message  # seeds 0-4 all certify on this map
    if res.feasible:
        path_pts = np.asarray(res.path)
        a, b = path_pts[:-1], path_pts[1:]
        d = np.full(len(a), np.inf)
        for k in range(0, len(centres), 500):  # exact segment-to-square distances, all squares
            d = np.minimum(d, ref_segment_square(a, b, centres[k:k + 500], 0.05, iters=60).min(axis=1))
        circ = np.linalg.norm(path_pts - [6.5, 1.5], axis=1) - 0.5
        assert d.min() >= scen.clearance - 1e-9
        assert circ.min() >= scen.clearance - 1e-9
        # the dense sample of the curve too
        assert ref_sd(path_pts, occ, 0.1, (-1.0, -0.5)).min() >= scen.clearance - 1e-9
    else:  # an infeasible answer must really come too close somewhere (it is never mislabelled)
        assert res.certificate is not None and not res.certificate.feasible


def test_bad_inputs_name_the_field(tmp_path):
    base = {"name": "x", "bounds": [0, 0, 5, 5], "start": [0.5, 0.5], "goal": [4.5, 4.5], "clearance": 0.0}

    def scen(obstacle):
        return scenario_from_dict({**base, "obstacles": [obstacle]}, base_dir=tmp_path)

    with pytest.raises(ScenarioError) as e:
        scen({"type": "occupancy_grid", "map": "missing.yaml"})
    assert e.value.field == "obstacles[0].map"
    with pytest.raises(ScenarioError) as e:
        scen({"type": "occupancy_grid"})
    assert e.value.field == "obstacles[0].map"
    with pytest.raises(ScenarioError) as e:
        scen({"type": "occupancy_grid", "map": "m.txt"})
    assert e.value.field == "obstacles[0].map"
    with pytest.raises(ScenarioError) as e:
        scenario_from_dict({**base, "obstacles": [{"type": "occupancy_grid", "map": "m.yaml"}]})
    assert e.value.field == "obstacles[0].map" and "absolute" in str(e.value)

    save_ros_map(OccupancyGrid(np.zeros((4, 4), bool), 1.0), tmp_path / "ok.yaml")
    text = (tmp_path / "ok.yaml").read_text()
    cases = {
        "resolution": text.replace("resolution: 1.0", "resolution: -0.5"),
        "resolution ": text.replace("resolution: 1.0", "resolution: fine"),
        "origin": text.replace("origin: [0.0, 0.0, 0.0]", "origin: [0.0, 0.0, 0.5]"),
        "origin ": text.replace("origin: [0.0, 0.0, 0.0]", "origin: [0.0]"),
        "image": text.replace("image: ok.pgm", "image: nothere.pgm"),
        "mode": text + "mode: fuzzy\n",
        "": "this is : : not yaml\n- [\n",
    }
    for k, (field, body) in enumerate(cases.items()):
        (tmp_path / f"bad{k}.yaml").write_text(body)
        with pytest.raises(ScenarioError) as e:
            scen({"type": "occupancy_grid", "map": f"bad{k}.yaml"})
        want = "obstacles[0].map" + (f".{field.strip()}" if field.strip() else "")
        assert e.value.field == want, (field, e.value)
    # a truncated image
    (tmp_path / "t.pgm").write_bytes(b"P5\n4 4\n255\n\x00\x00")
    (tmp_path / "t.yaml").write_text("image: t.pgm\nresolution: 1\norigin: [0, 0, 0]\n")
    with pytest.raises(ScenarioError, match="obstacles\\[0\\].map.image"):
        scen({"type": "occupancy_grid", "map": "t.yaml"})
    # start inside an occupied cell is rejected by the scenario's validation
    occ = np.zeros((5, 5), bool)
    occ[0, 0] = True
    save_ros_map(OccupancyGrid(occ, 1.0), tmp_path / "c.yaml")
    with pytest.raises(ScenarioError) as e:
        scen({"type": "occupancy_grid", "map": "c.yaml"})
    assert e.value.field == "start"
    with pytest.raises(ScenarioError) as e:
        OccupancyGrid(occ, 0.0)
    assert e.value.field == "resolution"
    with pytest.raises(ScenarioError):
        load_movingai_map(tmp_path / "ok.yaml")


@pytest.mark.skipif(not example_map_names(), reason="example maps not generated")
def test_example_maps_load_and_are_small():
    names = example_map_names()
    assert {"office", "warehouse", "field"} <= set(names)
    folder = Path(hp.__file__).parent / "maps"
    total = sum(p.stat().st_size for p in folder.iterdir() if p.is_file())
    assert total < 300_000
    for name in names:
        scen = load_example(name)
        grid = scen.world.grids[0]
        assert max(grid.shape) <= 1000
        # start and goal keep the clearance from the exact cells (validated on load) and the field is close
        xs, ys, values = grid.field(scen.world.bounds)
        pts = np.array([scen.start, scen.goal])
        assert np.all(grid.signed_distance(pts) >= scen.clearance)
        assert np.all(np.abs(grid.smooth_distance(pts, scen.world.bounds) - grid.signed_distance(pts))
                      <= SMOOTH_CUBIC_ERROR * grid.resolution)


def test_grid_line_pieces_cover_each_segment_and_lie_in_one_cell():
    """The pieces of a segment tile ``[0, 1]`` in order, and each lies in one closed cell (both
    ends in the cell of its midpoint), for random, axis-parallel, on-line and degenerate segments."""
    from hybridplan.geometry.squares import grid_line_pieces

    rng = np.random.default_rng(5)
    r, origin = 0.25, (-1.0, 0.5)
    a = rng.uniform(-3, 3, (60, 2))
    b = a + rng.normal(0, 2, (60, 2))
    on_line = np.array([[-1.0 + 3 * r, 0.2], [-1.0 + 3 * r, 2.9]])  # along a grid line x = x0 + 3 r
    a = np.vstack([a, on_line[:1], [[0.3, 0.3]], [[0.1, 0.1]]])
    b = np.vstack([b, on_line[1:], [[0.3, 2.3]], [[0.1, 0.1]]])
    owner, t0, t1 = grid_line_pieces(a, b, origin, r)
    assert np.all(t1 > t0)
    for k in range(len(a)):
        sel = owner == k
        assert sel.any()
        s0, s1 = t0[sel], t1[sel]
        assert s0[0] == 0.0 and s1[-1] == 1.0 and np.all(s0[1:] == s1[:-1])
        d = b[k] - a[k]
        mid = a[k] + 0.5 * (s0 + s1)[:, None] * d
        cell = np.floor((mid - origin) / r)
        for end in (s0, s1):
            p = a[k] + end[:, None] * d
            assert np.all((p - origin) / r >= cell - 1e-9) and np.all((p - origin) / r <= cell + 1 + 1e-9)
