"""Tunable blocks: fixed-structure controllers that map a parameter vector to a state space.

Every block has named input and output signals, ``p`` real parameters with readable names,
bounds and an initial value, and maps a parameter vector ``x`` (p,) to state-space matrices
``(A, B, C, D)`` with plain numpy (:meth:`TunableBlock.matrices`, used in the tuner's hot loop)
or to a python-control ``StateSpace`` with named signals (:meth:`TunableBlock.system`).

The members: :class:`Gain` (static, any shape, full / diagonal / fixed entries), :class:`PI`,
:class:`PID` (derivative filter fixed or tuned), :class:`TransferFunctionBlock` (fixed order,
SISO), :class:`StateSpaceBlock` (n states, any I/O size) and :class:`ExpressionBlock`
(a fixed expression of scalar :class:`RealParameter` s, e.g. a filter a / (s + a)).

Derivatives of the matrices with respect to the parameters (:meth:`TunableBlock.jacobian`) come
from the complex step for the built-in blocks (exact to rounding: their matrices are analytic
in x) and from central differences for :class:`ExpressionBlock`, whose user function may not
accept complex numbers.

Example
-------
>>> k = PI("K", "e", "u", kp=2.0, ki=1.0)
>>> k.param_names, round(float(k.system(k.initial)(1j).real), 6)
(('K.kp', 'K.ki'), 2.0)
"""

from __future__ import annotations

from .base import TunableBlock
from .expression import ExpressionBlock, RealParameter
from .gain import Gain
from .pid import PI, PID
from .state_space import StateSpaceBlock
from .transfer_function import TransferFunctionBlock

__all__ = [
    "PI",
    "PID",
    "ExpressionBlock",
    "Gain",
    "RealParameter",
    "StateSpaceBlock",
    "TransferFunctionBlock",
    "TunableBlock",
]
