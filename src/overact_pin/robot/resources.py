"""The URDF files shipped inside the package (``importlib.resources``).

Example
-------
>>> from overact_pin.robot import shipped_urdf
>>> shipped_urdf("planar_3r").name
'planar_3r.urdf'
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from ..exceptions import UnknownName


def _urdf_dir() -> Path:
    """Folder of the URDF files shipped with the package (inside the wheel)."""
    shipped = resources.files("overact_pin").joinpath("urdf")
    if shipped.is_dir():
        return Path(str(shipped))
    # Editable (development) install: the wheel's force-included copy does not exist; the
    # repository's top-level urdf/ folder is the source of truth.
    return Path(__file__).resolve().parents[3] / "urdf"


def shipped_urdf(name: str) -> Path:
    """Path of a URDF shipped with overact_pin, e.g. ``shipped_urdf("planar_3r")``.

    Example
    -------
    >>> shipped_urdf("planar_3r").name
    'planar_3r.urdf'
    """
    folder = _urdf_dir()
    path = folder / f"{name}.urdf"
    if not path.is_file():
        names = sorted(p.stem for p in folder.glob("*.urdf"))
        raise UnknownName(
            f"no shipped URDF named {name!r}; shipped robots: {', '.join(names)}",
            name=name,
            valid=names,
        )
    return path
