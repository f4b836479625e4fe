"""Compatibility module: the public names of the former ``hybridplan.grid``, from their new homes.

=========================================  ====================================================
:mod:`hybridplan.geometry.occupancy`       ``OccupancyGrid`` (cells, exact distances), ``rasterize``
:mod:`hybridplan.geometry.distance_field`  the smooth field and ``SMOOTH_*_ERROR`` bounds
:mod:`hybridplan.maps_io`                  ROS map_server and MovingAI readers and writers
:mod:`hybridplan.movingai_scen`            ``MovingAIQuery``, ``load_movingai_scen``
:mod:`hybridplan.datasets.maps`            ``example_map_names``, ``load_example``
=========================================  ====================================================

New code should import from those modules.
"""

from __future__ import annotations

from .datasets.maps import example_map_names, load_example
from .geometry.distance_field import SMOOTH_CENTRE_ERROR, SMOOTH_CUBIC_ERROR, SMOOTH_LINEAR_ERROR
from .geometry.occupancy import OccupancyGrid, rasterize
from .movingai_scen import MovingAIQuery, load_movingai_scen
from .maps_io import (
    MOVINGAI_REFERENCE_KIND,
    load_map,
    load_movingai_map,
    load_ros_map,
    parse_map_yaml,
    read_pgm,
    save_ros_map,
    write_pgm,
    write_png,
)

__all__ = [
    "OccupancyGrid",
    "MovingAIQuery",
    "MOVINGAI_REFERENCE_KIND",
    "load_map",
    "load_ros_map",
    "load_movingai_map",
    "load_movingai_scen",
    "save_ros_map",
    "rasterize",
    "read_pgm",
    "write_pgm",
    "write_png",
    "parse_map_yaml",
    "SMOOTH_CENTRE_ERROR",
    "SMOOTH_LINEAR_ERROR",
    "SMOOTH_CUBIC_ERROR",
    "example_map_names",
    "load_example",
]
