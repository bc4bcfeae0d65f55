"""Load and save occupancy maps: ROS map_server YAML + image, and Moving AI ``.map``/``.scen``.

One module per idea; every public name is importable from ``planner.world.maps``:

* :mod:`planner.world.maps.map_server` - load map_server maps (YAML + PGM/PNG/BMP) as a
  chosen real loader does (``load_map_yaml``, ``load_map_bytes``, ``LoadedMap``)
* :mod:`planner.world.maps.loader_rules` - pixel -> occupancy of ROS 1 map_server
  (``ros1``), Nav2 Humble (``nav2-humble``) and Nav2 Jazzy >= 1.3.7 (``nav2-jazzy``)
* :mod:`planner.world.maps.map_yaml` - the map YAML's keys parsed and validated
  (``check_map_yaml``; ``is_scenario_doc`` tells a scenario from a map by its keys)
* :mod:`planner.world.maps.image` - map images decoded to pixels
* :mod:`planner.world.maps.semantics` - the semantics names, default thresholds and
  map_saver's grey levels
* :mod:`planner.world.maps.saver` - ``save_map`` (map_saver's PGM + YAML, atomically)
* :mod:`planner.world.maps.movingai` - Moving AI ``.map`` and ``.scen`` files
* :mod:`planner.world.maps.diagnostics` - ``MapWarning`` (non-fatal problems)

Every loader raises :class:`planner.errors.MapLoadError` (and nothing else) for bad input; the
message names the file and the problem.
"""

from planner.world.maps.diagnostics import MapWarning
from planner.world.maps.image import DEFAULT_MAX_PIXELS, IMAGE_FORMATS
from planner.world.maps.map_server import LoadedMap, load_map_bytes, load_map_yaml
from planner.world.maps.map_yaml import MAX_YAML_BYTES, check_map_yaml, is_scenario_doc
from planner.world.maps.movingai import (
    ScenarioQuery,
    load_movingai_map,
    load_movingai_map_text,
    load_movingai_scen,
    load_movingai_scen_text,
)
from planner.world.maps.saver import save_map
from planner.world.maps.semantics import (
    DEFAULT_FREE_THRESH,
    DEFAULT_OCCUPIED_THRESH,
    SAVER_FREE,
    SAVER_OCCUPIED,
    SAVER_UNKNOWN,
    SEMANTICS,
    MapMode,
    Semantics,
    resolve_semantics,
)

__all__ = [
    "DEFAULT_FREE_THRESH",
    "DEFAULT_MAX_PIXELS",
    "DEFAULT_OCCUPIED_THRESH",
    "IMAGE_FORMATS",
    "MAX_YAML_BYTES",
    "SAVER_FREE",
    "SAVER_OCCUPIED",
    "SAVER_UNKNOWN",
    "SEMANTICS",
    "LoadedMap",
    "MapMode",
    "MapWarning",
    "ScenarioQuery",
    "Semantics",
    "load_map_bytes",
    "load_map_yaml",
    "load_movingai_map",
    "load_movingai_map_text",
    "load_movingai_scen",
    "load_movingai_scen_text",
    "check_map_yaml",
    "is_scenario_doc",
    "resolve_semantics",
    "save_map",
]
