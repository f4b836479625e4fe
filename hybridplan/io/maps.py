"""Reading and writing occupancy-grid map files: ROS map_server maps and MovingAI benchmarks.

Images are decoded and encoded by Pillow, YAML parsed by PyYAML; both are imported inside the
functions that use them, so importing this module stays cheap. The grid conventions (rows from the
bottom, ``origin`` the lower-left corner of cell ``(0, 0)``) are those of
:mod:`hybridplan.geometry.occupancy`; images store their top row first, so the loaders flip them.

File formats
------------
* ROS map_server YAML (``image``, ``resolution``, ``origin``, ``negate``, ``occupied_thresh``,
  ``free_thresh``, ``mode``) with a PGM (P5 binary or P2 ASCII, 8 or 16 bit) or PNG image. A pixel
  ``x`` in ``[0, 255]`` has occupancy ``p = (255 - x) / 255`` (``x / 255`` with ``negate: 1``); it is
  occupied if ``p > occupied_thresh``, free if ``p < free_thresh`` and *unknown* otherwise. **Unknown
  cells are treated as occupied** (the robot must not plan through unexplored space). ``mode: scale``
  gives the same boolean map as ``trinary`` (its intermediate values are unknown cells); with
  ``mode: raw`` the pixel value is the occupancy in percent (``0`` free, ``100`` occupied, above 100
  unknown) and the thresholds apply to ``value / 100``. Colour images are averaged over their colour
  channels; in ``scale`` mode a fully transparent pixel is unknown.
* MovingAI ``.map`` (``type octile``): ``.``, ``G`` and ``S`` (swamp) are passable; ``@``, ``O``,
  ``T`` and ``W`` (water, which MovingAI robots cannot enter from land) are obstacles. Resolution 1,
  origin ``(0, 0)``; the file's first row is the top of the map, so MovingAI cell ``(x, y)`` (column
  ``x``, file row ``y`` counted downwards) has its centre at world ``(x + 0.5, H - y - 0.5)``.
* MovingAI ``.scen`` (version 1) queries become scenarios in :mod:`hybridplan.io.movingai`.
"""

from __future__ import annotations

import math
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ScenarioError
from ..geometry.occupancy import OccupancyGrid

__all__ = [
    "MOVINGAI_REFERENCE_KIND",
    "load_map",
    "load_ros_map",
    "load_movingai_map",
    "save_ros_map",
    "read_pgm",
    "write_pgm",
    "write_png",
    "parse_map_yaml",
]

#: ``Scenario.reference_kind`` of the scenarios :func:`hybridplan.io.movingai.load_movingai_scen` makes
MOVINGAI_REFERENCE_KIND = "movingai 8-connected grid length"

#: MovingAI terrain: passable characters (everything else listed in the format is an obstacle)
_MOVINGAI_FREE = frozenset(".GS")
_MOVINGAI_BLOCKED = frozenset("@OTW")


# ------------------------------------------------------------------------------------------------
# images (Pillow)


def read_pgm(path: str | Path, key: str = "image") -> tuple[np.ndarray, int]:
    """Read a PGM image (P5 binary or P2 ASCII; 8 or 16 bit).

    Returns
    -------
    image : ndarray of int, shape (height, width)
        Grey values, top row first (as stored), in ``[0, maxval]``.
    maxval : int
        255 for an 8-bit image, 65535 for a 16-bit one (Pillow rescales a header ``maxval`` below
        256, or between 256 and 65535, to these).
    """
    path = Path(path)
    try:
        with path.open("rb") as f:
            magic = f.read(2)
    except OSError as exc:
        raise ScenarioError(key, "a readable PGM file", str(path), detail=exc.strerror) from None
    if magic not in (b"P5", b"P2"):
        raise ScenarioError(key, "a PGM image (P5 or P2)", magic, detail=str(path))
    from PIL import Image

    try:
        with Image.open(path, formats=["PPM"]) as im:
            im.load()
            mode = im.mode
            img = np.asarray(im).astype(np.int64)
    except Exception as exc:  # noqa: BLE001 - any decoder failure (truncated, malformed) is a bad file
        raise ScenarioError(key, "a readable PGM image", str(path), detail=str(exc)[:80]) from None
    if img.ndim != 2:
        raise ScenarioError(key, "a grey PGM image", img.shape, detail=str(path))
    return img, 65535 if mode.startswith("I") else 255


def write_pgm(path: str | Path, image: np.ndarray) -> None:
    """Write an 8-bit grey image ``(height, width)`` (top row first) as binary PGM (P5)."""
    img = np.asarray(image)
    if img.ndim != 2 or img.min(initial=0) < 0 or img.max(initial=0) > 255:
        raise ValueError("image: expected a 2-D array of values in [0, 255]")
    from PIL import Image

    Image.fromarray(np.ascontiguousarray(img, dtype=np.uint8)).save(path, format="PPM")


def write_png(path: str | Path, image: np.ndarray) -> None:
    """Write an 8-bit grey image ``(height, width)`` (top row first) as PNG."""
    img = np.ascontiguousarray(np.asarray(image), dtype=np.uint8)
    if img.ndim != 2:
        raise ValueError("image: expected a 2-D array")
    from PIL import Image

    Image.fromarray(img).save(path, format="PNG", compress_level=9)


def _grey_alpha(im) -> tuple[np.ndarray, np.ndarray | None]:
    """Grey in ``[0, 255]`` (colour channels averaged) and alpha in ``[0, 1]`` (or None) of a Pillow image."""
    mode = im.mode
    if mode == "1":
        return np.asarray(im, dtype=float) * 255.0, None
    if mode == "L":
        return np.asarray(im, dtype=float), None
    if mode == "I" or mode.startswith("I;16"):  # 16-bit grey
        return np.asarray(im, dtype=float) * (255.0 / 65535.0), None
    if mode == "RGB":
        return np.asarray(im, dtype=float).mean(axis=2), None
    rgba = np.asarray(im.convert("RGBA"), dtype=float)  # palette, grey + alpha, RGBA, ...
    return rgba[..., :3].mean(axis=2), rgba[..., 3] / 255.0


def _read_image(path: Path, key: str) -> tuple[np.ndarray, np.ndarray | None]:
    """Grey values in ``[0, 255]`` (float, top row first) and the alpha channel in ``[0, 1]`` if any."""
    suffix = path.suffix.lower()
    if suffix in (".pgm", ".pnm"):
        img, maxval = read_pgm(path, key)
        return img.astype(float) * (255.0 / maxval), None
    if not path.is_file():
        raise ScenarioError(key, "an existing image file", str(path), detail="no such file")
    from PIL import Image

    try:
        with Image.open(path) as im:
            im.load()
            grey, alpha = _grey_alpha(im)
    except Exception as exc:  # noqa: BLE001 - any decoder failure is a bad file
        raise ScenarioError(key, "a readable PGM or PNG image", str(path), detail=str(exc)[:80]) from None
    if grey.ndim != 2:
        raise ScenarioError(key, "a 2-D grey or colour image", grey.shape)
    return grey, alpha


# ------------------------------------------------------------------------------------------------
# ROS map_server YAML (PyYAML)


@lru_cache(maxsize=1)
def _map_loader():
    """PyYAML's safe loader, also reading ``1e-2`` (no dot) as a float, as map_server's yaml-cpp does."""
    import re

    import yaml

    class MapLoader(yaml.SafeLoader):
        pass

    MapLoader.add_implicit_resolver(
        "tag:yaml.org,2002:float", re.compile(r"^[-+]?(?:[0-9][0-9_]*)?(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
        list("-+0123456789."))
    return MapLoader


def parse_map_yaml(text: str, key: str = "map") -> dict:
    """Parse the YAML of a ROS map_server map (PyYAML's safe loader) into a dict.

    An empty document is ``{}``. Numbers such as ``1e-2`` are floats (YAML 1.2, as map_server reads
    them), not the strings of YAML 1.1.

    Raises
    ------
    ScenarioError
        Naming ``key`` and the offending line, when the text is not YAML or not a mapping.
    """
    import yaml

    try:
        data = yaml.load(text, Loader=_map_loader())  # noqa: S506 - a SafeLoader subclass
    except (yaml.YAMLError, ValueError) as exc:
        mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
        lines = text.splitlines()
        if mark is not None and 0 <= mark.line < len(lines):
            raise ScenarioError(key, "a map_server YAML of 'key: value' lines", lines[mark.line].strip(),
                                detail=f"line {mark.line + 1}") from None
        raise ScenarioError(key, "a map_server YAML of 'key: value' lines", text.strip(),
                            detail=str(exc).splitlines()[0][:80] if str(exc) else None) from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ScenarioError(key, "a map_server YAML of 'key: value' lines", data)
    return data


def _yaml_number(data: dict, name: str, key: str, default: Any = None, *, required: bool = False) -> float:
    if name not in data:
        if required:
            raise ScenarioError(f"{key}.{name}", "a value (required by map_server)", None, detail="missing key")
        return default
    v = data[name]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ScenarioError(f"{key}.{name}", "a finite number", v)
    return float(v)


def load_ros_map(yaml_path: str | Path, key: str = "map", *, source: str | None = None) -> OccupancyGrid:
    """Load a ROS map_server map (YAML + PGM/PNG image).

    Parameters
    ----------
    yaml_path : path
        The YAML file; its ``image`` is relative to the YAML's folder.
    key : str
        Field name used in error messages (e.g. ``"obstacles[0].map"``); YAML keys are reported as
        ``key.resolution`` etc.
    source : str, optional
        The path to record for :meth:`OccupancyGrid.to_dict` (default: ``str(yaml_path)``).

    Notes
    -----
    Occupied: ``p > occupied_thresh``; free: ``p < free_thresh``; unknown (in between) counts as
    occupied. See the module docstring for ``negate`` and ``mode``.
    """
    yaml_path = Path(yaml_path)
    try:
        text = yaml_path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(key, "a readable map YAML file", str(yaml_path),
                            detail=getattr(exc, "strerror", None) or "not text") from None
    data = parse_map_yaml(text, key)
    if "image" not in data:
        raise ScenarioError(f"{key}.image", "an image file name (required by map_server)", None, detail="missing key")
    image = data["image"]
    if not isinstance(image, str) or not image:
        raise ScenarioError(f"{key}.image", "an image file name", image)
    res = _yaml_number(data, "resolution", key, required=True)
    if res <= 0:
        raise ScenarioError(f"{key}.resolution", "a number > 0 (metres per cell)", data["resolution"])
    if "origin" not in data:
        raise ScenarioError(f"{key}.origin", "[x, y, yaw] (required by map_server)", None, detail="missing key")
    origin = data["origin"]
    if not isinstance(origin, list) or len(origin) not in (2, 3) or any(
            isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) for v in origin):
        raise ScenarioError(f"{key}.origin", "[x, y, yaw] of finite numbers", origin)
    if len(origin) == 3 and abs(float(origin[2])) > 1e-12:
        raise ScenarioError(f"{key}.origin", "a yaw of 0 (rotated maps are not supported)", origin)
    negate = data.get("negate", 0)
    if negate not in (0, 1, True, False):
        raise ScenarioError(f"{key}.negate", "0 or 1", negate)
    occ_t = _yaml_number(data, "occupied_thresh", key, 0.65)
    free_t = _yaml_number(data, "free_thresh", key, 0.196)
    if not (0.0 <= free_t <= occ_t <= 1.0):
        raise ScenarioError(f"{key}.free_thresh", f"0 <= free_thresh <= occupied_thresh={occ_t:g} <= 1", free_t)
    mode = data.get("mode", "trinary")
    if mode not in ("trinary", "scale", "raw"):
        raise ScenarioError(f"{key}.mode", "'trinary', 'scale' or 'raw'", mode)
    img_path = Path(image)
    if not img_path.is_absolute():
        img_path = yaml_path.parent / img_path
    if not img_path.exists():
        raise ScenarioError(f"{key}.image", "an existing image file", str(img_path), detail="no such file")
    grey, alpha = _read_image(img_path, f"{key}.image")
    if mode == "raw":
        value = np.rint(grey)
        p = value / 100.0
        occupied = ~(p < free_t)
    else:
        p = grey / 255.0 if negate else (255.0 - grey) / 255.0
        occupied = ~(p < free_t)  # occupied (p > occupied_thresh) or unknown
        if mode == "scale" and alpha is not None:
            occupied |= alpha <= 0.0
    return OccupancyGrid(occupied[::-1], res, (float(origin[0]), float(origin[1])),
                         str(yaml_path) if source is None else source, yaml_path)


def save_ros_map(grid: OccupancyGrid, yaml_path: str | Path, *, image_format: str = "pgm") -> Path:
    """Write a grid as a ROS map_server map: ``<stem>.pgm`` (or ``.png``) next to the YAML.

    Occupied cells are black (0), free cells 254 (map_saver's values); the YAML has the grid's
    ``resolution`` and ``origin`` (yaw 0), ``negate: 0``, ``occupied_thresh: 0.65`` and
    ``free_thresh: 0.196``. Returns the image path.
    """
    if image_format not in ("pgm", "png"):
        raise ValueError(f"image_format: expected 'pgm' or 'png', got {image_format!r}")
    yaml_path = Path(yaml_path)
    img_path = yaml_path.with_suffix("." + image_format)
    img = np.where(grid.occupied[::-1], 0, 254).astype(np.uint8)
    (write_pgm if image_format == "pgm" else write_png)(img_path, img)
    x0, y0 = grid.origin
    yaml_path.write_text(
        f"image: {img_path.name}\n"
        f"resolution: {grid.resolution!r}\n"
        f"origin: [{x0!r}, {y0!r}, 0.0]\n"
        "negate: 0\n"
        "occupied_thresh: 0.65\n"
        "free_thresh: 0.196\n"
        "mode: trinary\n"
    )
    return img_path


# ------------------------------------------------------------------------------------------------
# MovingAI


def _text_lines(path: Path, key: str, expected: str) -> list[str]:
    """The lines of a text file; an unreadable or binary file is a :class:`ScenarioError` on ``key``."""
    try:
        return path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(key, expected, str(path), detail=getattr(exc, "strerror", None) or "not text") from None


def load_movingai_map(path: str | Path, key: str = "map", *, source: str | None = None) -> OccupancyGrid:
    """Load a MovingAI ``.map`` file (octile). Resolution 1, origin ``(0, 0)``; ``W`` is an obstacle.

    MovingAI cell ``(x, y)`` (column ``x``, file row ``y`` from the top) is grid cell
    ``(H - 1 - y, x)`` with centre ``(x + 0.5, H - y - 0.5)``.
    """
    path = Path(path)
    lines = _text_lines(path, key, "a readable MovingAI .map file")
    header: dict[str, str] = {}
    i = 0
    while i < len(lines):
        line = lines[i].strip()
        i += 1
        if not line:
            continue
        if line.lower() == "map":
            break
        parts = line.split(None, 1)
        if len(parts) != 2:
            raise ScenarioError(key, "a MovingAI header line ('type', 'height', 'width', 'map')", line, detail=f"line {i}")
        header[parts[0].lower()] = parts[1].strip()
    else:
        raise ScenarioError(key, "a MovingAI map with a 'map' line before the rows", str(path), detail="no 'map' line")
    if header.get("type", "octile") != "octile":
        raise ScenarioError(f"{key}.type", "'octile'", header.get("type"))
    dims = {}
    for name in ("height", "width"):
        if name not in header:
            raise ScenarioError(f"{key}.{name}", "a positive integer", None, detail="missing key")
        try:
            dims[name] = int(header[name])
        except ValueError:
            raise ScenarioError(f"{key}.{name}", "a positive integer", header[name]) from None
        if dims[name] <= 0:
            raise ScenarioError(f"{key}.{name}", "a positive integer", dims[name])
    hgt, w = dims["height"], dims["width"]
    rows = [ln.rstrip("\r\n") for ln in lines[i:i + hgt]]
    if len(rows) < hgt:
        raise ScenarioError(f"{key}.height", f"{hgt} map rows", len(rows), detail="truncated map")
    grid = np.empty((hgt, w), dtype=bool)
    for r, row in enumerate(rows):
        if len(row) < w:
            raise ScenarioError(key, f"rows of {w} characters", len(row), detail=f"map row {r}")
        chars = set(row[:w])
        unknown = chars - _MOVINGAI_FREE - _MOVINGAI_BLOCKED
        if unknown:
            raise ScenarioError(key, "terrain characters among '.GS@OTW'", "".join(sorted(unknown)), detail=f"map row {r}")
        grid[r] = [c not in _MOVINGAI_FREE for c in row[:w]]
    return OccupancyGrid(grid[::-1], 1.0, (0.0, 0.0), str(path) if source is None else source, path)


def load_map(path: str | Path, key: str = "map", *, source: str | None = None) -> OccupancyGrid:
    """Load a ROS map_server YAML (``.yaml``/``.yml``) or a MovingAI ``.map`` file."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix in (".yaml", ".yml"):
        loader = load_ros_map
    elif suffix == ".map":
        loader = load_movingai_map
    else:
        raise ScenarioError(key, "a ROS map_server .yaml or a MovingAI .map file", str(path), detail="unknown file type")
    if not path.is_file():
        raise ScenarioError(key, "an existing map file", str(path), detail="no such file")
    return loader(path, key, source=source)
