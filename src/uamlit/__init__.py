"""uamlit: obstacle-aware 4D trajectory design for eVTOL air taxis (GCS-OCP).

The package follows the book, one stage per subpackage, data flowing one way:

* :mod:`uamlit.data` (chapter 1): coordinates and frames (``geo``), the building file (``buildings``,
  ``download``), scenarios and named places (``scenarios``, ``places``), the obstacles at a cruise altitude
  (``obstacles``), the wind (``wind``), and the free-space checks (``freespace``);
* :mod:`uamlit.decomposition` (chapter 2): the convex regions (``regions``), IRIS in parts (the modules
  listed in :mod:`uamlit.decomposition`) and the shortest path among obstacles (``visibility``);
* :mod:`uamlit.planning` (chapter 3): the Graph of Convex Sets planner (``gcs``);
* :mod:`uamlit.trajectory` (chapters 4-5): the flight model (``dynamics``), the OCP (``ocp``), the
  bound-driven Algorithm 1 (``algorithm1``), the lower bound (``bounds``), verification as flown
  (``verify``) and BL1 (``baselines``);
* :mod:`uamlit.report` (chapter 6): tables (``tables``), figures (``plots``), maps (``maps``), the plan's
  files (``outputs``) and the 4D formats (``exports``);

and at the top the parameters of the paper (``params``), the pipeline that chains the stages
(``pipeline``), the Dask batch runner (``batch``), the book (``book``), file helpers (``io``) and the
command line (``cli``). Every module named here in parentheses is also reachable by its short name,
``from uamlit import ocp``, so notebooks read naturally; it is imported on first use.
"""

from __future__ import annotations

import importlib
from types import ModuleType

__version__ = "0.1.0"

#: Short module name -> its subpackage.
_HOMES = {
    "data": ("geo", "buildings", "download", "scenarios", "places", "obstacles", "wind", "freespace"),
    "decomposition": ("regions", "visibility"),
    "planning": ("gcs",),
    "trajectory": ("dynamics", "ocp", "verify", "bounds", "baselines", "algorithm1"),
    "report": ("tables", "plots", "maps", "outputs", "exports"),
}
_MODULES = {m: f"uamlit.{pkg}.{m}" for pkg, mods in _HOMES.items() for m in mods}


def __getattr__(name: str) -> ModuleType:
    """``uamlit.<module>`` for the short names of :data:`_MODULES` (imported on first use)."""
    if name in _MODULES:
        module = importlib.import_module(_MODULES[name])
        globals()[name] = module
        return module
    raise AttributeError(f"module 'uamlit' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_MODULES])
