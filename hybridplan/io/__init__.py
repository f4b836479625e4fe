"""Reading and writing: scenario and result JSON (:mod:`.json_files`), occupancy-grid map files
(:mod:`.maps`: ROS map_server YAML + PGM/PNG through PyYAML and Pillow, MovingAI ``.map``) and
MovingAI ``.scen`` queries (:mod:`.movingai`).

Only :mod:`.json_files` is imported with the package; the map readers load on first use.
"""

from .json_files import as_scenario, load_result, load_scenario, save_result, save_scenario, scenario_from_dict

__all__ = ["load_scenario", "scenario_from_dict", "save_scenario", "save_result", "load_result", "as_scenario"]
