"""Controller structures of the structured H∞ design: PI and PID with a derivative filter (§5)."""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import ArrayLike

from .._validation import FloatArray, as_array, positive
from ..exceptions import InvalidInput, UnknownName

#: Names accepted by ``structure=``.
STRUCTURES = ("pi", "pid")


@dataclass(frozen=True, eq=False)
class ControllerStructure:
    """A controller K(s) = nK(s) / dK(s) whose numerator is linear in the tunable gains.

    ``nK(s) = sum_i gains[i] * num_basis[i](s)`` and ``dK`` is fixed; dK(0) = 0 (integral action)
    so that S / S_des stays bounded at DC. Polynomials are coefficient rows in descending powers
    of s (the numpy / python-control convention), all of the same length q = len(den).

    Parameters
    ----------
    name
        Short name (``"pi"``, ``"pid"``).
    gain_names
        Names of the p tunable gains, in order.
    num_basis
        (p, q) numerator basis polynomials.
    den
        (q,) denominator dK, last coefficient 0.
    n_f
        Derivative filter bandwidth [rad/s] (``None`` if there is no derivative term).

    Example
    -------
    >>> s = ControllerStructure.pid(n_f=50.0)
    >>> s.gain_names, s.transfer_function([2.0, 1.0, 0.5]).den[0][0].tolist()
    (('kp', 'ki', 'kd'), [1.0, 50.0, 0.0])
    """

    name: str
    gain_names: tuple[str, ...]
    num_basis: FloatArray
    den: FloatArray
    n_f: float | None = None

    def __post_init__(self) -> None:
        basis = as_array(self.num_basis, "num_basis", (len(self.gain_names), None))
        den = as_array(self.den, "den", (basis.shape[1],))
        if den[-1] != 0.0 or den[0] == 0.0:
            raise InvalidInput(
                f"den = {den.tolist()} must have a zero constant term (integral action) and a "
                "non-zero leading coefficient",
                name="den",
                value=den,
            )
        object.__setattr__(self, "num_basis", basis)
        object.__setattr__(self, "den", den)

    @classmethod
    def pi(cls) -> ControllerStructure:
        """Return the PI structure K = kp + ki/s (kp [1/s], ki [1/s^2])."""
        return cls("pi", ("kp", "ki"), np.array([[1.0, 0.0], [0.0, 1.0]]), np.array([1.0, 0.0]))

    @classmethod
    def pid(cls, n_f: float) -> ControllerStructure:
        """Return the filtered PID K = kp + ki/s + kd s / (1 + s/n_f).

        Written over the common denominator s (s + n_f):
        K = [kp (s^2 + n_f s) + ki (s + n_f) + kd n_f s^2] / (s^2 + n_f s); kd [-], n_f [rad/s].
        """
        n = positive(n_f, "n_f")
        basis = np.array([[1.0, n, 0.0], [0.0, 1.0, n], [n, 0.0, 0.0]])
        return cls("pid", ("kp", "ki", "kd"), basis, np.array([1.0, n, 0.0]), n_f=n)

    @property
    def n_gains(self) -> int:
        """Number p of tunable gains."""
        return len(self.gain_names)

    def numerator(self, gains: ArrayLike) -> FloatArray:
        """Return nK's coefficients, shape (q,) for gains (p,) or (c, q) for gains (c, p)."""
        return np.asarray(gains, dtype=np.float64) @ self.num_basis

    def transfer_function(self, gains: ArrayLike) -> control.TransferFunction:
        """Return K(s) for the gains (p,) as a python-control ``TransferFunction``."""
        g = as_array(gains, "gains", (self.n_gains,))
        return control.tf(self.numerator(g), self.den)


def controller_structure(name: str, *, n_f: float | None = None) -> ControllerStructure:
    """Return the structure called ``name`` (one of :data:`STRUCTURES`).

    Parameters
    ----------
    name
        ``"pi"`` or ``"pid"``.
    n_f
        Derivative filter bandwidth [rad/s], required for ``"pid"``.

    Example
    -------
    >>> controller_structure("pi").gain_names
    ('kp', 'ki')
    """
    key = str(name).lower()
    if key == "pi":
        return ControllerStructure.pi()
    if key == "pid":
        if n_f is None:
            raise InvalidInput("structure 'pid' needs a derivative filter n_f > 0 [rad/s]",
                               name="n_f", value=n_f)
        return ControllerStructure.pid(n_f)
    raise UnknownName(f"structure = {name!r} is not one of {list(STRUCTURES)}", name="structure",
                      value=name)


