"""Physical plausibility of a robot's masses, inertias and numbers, checked when it is loaded.

A body is physically possible when its mass is finite and positive and its rotational inertia
about the centre of mass is symmetric positive semi-definite with principal moments that obey
the triangle inequalities (each at most the sum of the other two). Two limits are accepted:

- a massless frame (mass 0 and inertia 0), which URDFs use for links without ``<inertial>``
  (tool frames, bases): it adds nothing to M(q), and a joint that moves only massless bodies
  is caught where dynamics are needed (:meth:`~overact_pin.robot.Robot.check_mass_matrix`);
- a zero principal moment (a point mass, a thin rod: the boundary of the triangle inequality).

Checked twice: per URDF ``<link>`` (before Pinocchio merges links joined by fixed joints, so
a negative mass cannot hide in a sum) and per body of the parsed model (any source).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

from .._validation import FloatArray
from ..exceptions import RobotModelError

# Relative tolerance of the eigenvalue and triangle tests (URDF values are printed decimals).
_RTOL = 1e-9


def check_body(what: str, mass: float, inertia: FloatArray) -> None:
    """Raise :class:`RobotModelError` unless ``mass`` and ``inertia`` are physically possible.

    Parameters
    ----------
    what
        The body, for the message (e.g. ``"link 'link2'"``).
    mass
        Mass [kg].
    inertia
        Rotational inertia about the centre of mass (3, 3) [kg m²].

    Example
    -------
    >>> import numpy as np
    >>> check_body("link 'rod'", 1.0, np.diag([2e-4, 0.0133, 0.0133]))
    >>> check_body("link 'rod'", -1.0, np.eye(3))
    Traceback (most recent call last):
    ...
    overact_pin.exceptions.RobotModelError: link 'rod' has mass -1 kg, expected > 0 ...
    """
    inert = np.asarray(inertia, dtype=float)
    if not math.isfinite(mass) or not np.isfinite(inert).all():
        raise RobotModelError(f"{what} has a non-finite mass or inertia (mass = {mass!r} kg, "
                              f"inertia = {inert.tolist()} kg m²), expected finite values",
                              body=what, mass=mass, inertia=inert)
    scale = max(float(np.abs(inert).max()), 1e-300)
    if mass == 0.0:
        if np.abs(inert).max() > 0.0:
            raise RobotModelError(
                f"{what} has mass 0 kg but a non-zero inertia {inert.tolist()} kg m², expected a "
                "positive mass (or a massless frame: mass 0 and inertia 0)",
                body=what, mass=mass, inertia=inert)
        return
    if mass < 0.0:
        raise RobotModelError(f"{what} has mass {mass:g} kg, expected > 0 (a massless frame "
                              "has mass 0 and inertia 0)", body=what, mass=mass, inertia=inert)
    if np.abs(inert - inert.T).max() > _RTOL * scale:
        raise RobotModelError(f"{what} has a non-symmetric inertia {inert.tolist()} kg m²",
                              body=what, mass=mass, inertia=inert)
    moments = np.linalg.eigvalsh(0.5 * (inert + inert.T))
    tol = _RTOL * scale
    if moments[0] < -tol:
        raise RobotModelError(
            f"{what} has an inertia that is not positive definite: principal moments "
            f"{moments.tolist()} kg m², expected all >= 0", body=what, mass=mass, inertia=inert)
    a, b, c = moments
    if c > a + b + tol:
        raise RobotModelError(
            f"{what} has principal moments of inertia {moments.tolist()} kg m² that break the "
            f"triangle inequality ({c:g} > {a:g} + {b:g}): no rigid body has them",
            body=what, mass=mass, inertia=inert)


def _attr(element: ET.Element | None, key: str, default: float = 0.0) -> float:
    if element is None or element.get(key) is None:
        return default
    text = str(element.get(key))
    try:
        return float(text)
    except ValueError as e:
        raise RobotModelError(f"URDF value {key} = {text!r} is not a number") from e


def check_urdf_links(text: str) -> None:
    """Check the ``<inertial>`` of every ``<link>`` of a URDF text (see :func:`check_body`).

    Every attribute of a link or joint that holds NaN is refused first (Pinocchio's parser
    would report it as an unreadable file, or read it).

    Example
    -------
    >>> check_urdf_links('<robot name="r"><link name="a"><inertial><mass value="0"/>'
    ...                  '<inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/>'
    ...                  '</inertial></link></robot>')
    Traceback (most recent call last):
    ...
    overact_pin.exceptions.RobotModelError: link 'a' has mass 0 kg but a non-zero inertia ...
    """
    try:
        root = ET.fromstring(text)
    except ET.ParseError:
        return  # Pinocchio's parser reports malformed XML
    for kind in ("link", "joint"):
        for owner in root.iter(kind):
            for element in owner.iter():
                for key, value in element.attrib.items():
                    if any(tok.lower().lstrip("+-") == "nan" for tok in value.split()):
                        raise RobotModelError(
                            f"{kind} {owner.get('name', '?')!r}: <{element.tag}> {key} = "
                            f"{value!r} holds NaN, expected numbers", body=owner.get("name"))
    for link in root.iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        name = link.get("name", "?")
        mass = _attr(inertial.find("mass"), "value")
        el = inertial.find("inertia")
        k = {key: _attr(el, key) for key in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")}
        inertia = np.array([[k["ixx"], k["ixy"], k["ixz"]],
                            [k["ixy"], k["iyy"], k["iyz"]],
                            [k["ixz"], k["iyz"], k["izz"]]])
        check_body(f"link {name!r}", mass, inertia)
        origin = inertial.find("origin")
        if origin is not None:
            for key in ("xyz", "rpy"):
                values = origin.get(key, "0 0 0").split()
                if not all(math.isfinite(float(v)) for v in values):
                    raise RobotModelError(f"link {name!r}: inertial origin {key} = "
                                          f"{origin.get(key)!r}, expected finite numbers",
                                          body=name)


def check_model(model: pin.Model) -> None:
    """Check every body, joint placement and joint limit of a parsed Pinocchio model.

    Each joint's body (the links it moves, merged by Pinocchio) must pass :func:`check_body`;
    joint placements must be finite and position limits must not be NaN (infinite is allowed:
    an unlimited joint).

    Example
    -------
    >>> from overact_pin import Robot
    >>> check_model(Robot.planar_3r().model)
    """
    for jid in range(1, model.njoints):
        joint = model.names[jid]
        body = model.inertias[jid]
        check_body(f"the body of joint {joint!r}", float(body.mass), np.array(body.inertia))
        if not np.isfinite(np.array(body.lever)).all():
            raise RobotModelError(f"the body of joint {joint!r} has centre of mass "
                                  f"{np.array(body.lever).tolist()} m, expected finite values",
                                  joint=joint)
        place = model.jointPlacements[jid]
        if not (np.isfinite(place.translation).all() and np.isfinite(place.rotation).all()):
            raise RobotModelError(f"joint {joint!r} has a non-finite origin "
                                  f"(xyz = {np.array(place.translation).tolist()})",
                                  joint=joint)
    for key in ("lowerPositionLimit", "upperPositionLimit", "velocityLimit"):
        values = np.array(getattr(model, key), dtype=float)
        if np.isnan(values).any():
            raise RobotModelError(f"the model's {key} {values.tolist()} holds NaN, expected "
                                  "numbers (or ±inf for none)", limit=key)


__all__ = ["check_body", "check_model", "check_urdf_links"]
