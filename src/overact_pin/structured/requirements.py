"""Design requirements: each is soft (minimised) or hard (value <= 1), on every model.

Every requirement has a normalised value: <= 1 means met. Frequency-domain requirements are
weighted H-infinity norms ``scale * || W_out T W_in ||_inf`` of a closed-loop transfer T
between named signals (or at an analysis point); :class:`Poles` acts on the closed-loop poles.

- :class:`WeightedGain`: ||W_out T_{z w} W_in||_inf / bound between named signals.
- :class:`Sensitivity` / :class:`ComplementarySensitivity`: S or T at an analysis point
  against a maximum-gain template (value ||S / template||_inf).
- :class:`Tracking`: the error r - y against a first-order template set by a response time.
- :class:`Margins`: disk-based gain / phase margins at a point: alpha_0 ||S + (sigma - 1)/2 I||
  (Seiler, Packard, Gahinet 2020), certified against :func:`control.disk_margins`.
- :class:`Poles`: minimum decay rate, minimum damping, maximum natural frequency.

Explicit delays in the loop are components (:class:`~.models.Delay`), exact on the frequency
axis; a delay margin is then "the requirements still hold with the delay in the loop".

Example
-------
>>> import control
>>> s = control.tf("s")
>>> req = Sensitivity("y", max_gain=2 * s / (s + 3), hard=True)
>>> req.hard, req.label
(True, 'S at y')
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import control
import numpy as np
from numpy.typing import NDArray

from ..exceptions import InvalidInput
from .interconnect import Interconnection

if TYPE_CHECKING:
    from .delay_requirement import DelaySpec

FloatArray = NDArray[np.float64]
SS = tuple[FloatArray, FloatArray, FloatArray, FloatArray]


@dataclass(frozen=True)
class GainSpec:
    """A compiled frequency-domain requirement (internal).

    ``value = scale * sup_w sigma_max(W_out(jw) rows Q(jw) [:, w_cols] W_in(jw))``.
    """

    label: str
    hard: bool
    w_cols: tuple[int, ...]
    rows: FloatArray
    w_in: SS | None
    w_out: SS | None
    scale: float
    bound_text: str


@dataclass(frozen=True)
class PoleSpec:
    """A compiled pole-location requirement (internal)."""

    label: str
    hard: bool
    min_decay: float
    min_damping: float
    max_frequency: float


def _weight(w: Any, size: int, what: str, invert: bool = False) -> SS | None:
    """State-space matrices of a weight (SISO applied to each of ``size`` channels)."""
    if w is None:
        return None
    if isinstance(w, (int, float)):
        w = control.tf([float(w)], [1.0])
    if not isinstance(w, control.LTI):
        raise InvalidInput(f"{what} = {w!r}, expected a python-control system or a number",
                           name=what, value=w)
    if invert:
        tf = control.tf(w)
        if tf.ninputs != 1 or tf.noutputs != 1:
            raise InvalidInput(f"{what}: the template must be SISO", name=what, value=w)
        num, den = np.trim_zeros(tf.num[0][0], "f"), np.trim_zeros(tf.den[0][0], "f")
        if num.size != den.size:
            raise InvalidInput(f"{what}: the template {tf} must be biproper (as many zeros as "
                               "poles) to be inverted into a weight", name=what, value=w)
        w = control.tf(den, num)
    ss = control.ss(w)
    mats = [np.asarray(m, dtype=float) for m in (ss.A, ss.B, ss.C, ss.D)]
    if not all(np.all(np.isfinite(m)) for m in mats):
        raise InvalidInput(f"{what} has non-finite entries", name=what, value=w)
    if ss.ninputs == 1 and ss.noutputs == 1 and size > 1:
        eye = np.eye(size)
        mats = [np.kron(eye, m) for m in mats]
    elif (ss.noutputs, ss.ninputs) != (size, size):
        raise InvalidInput(f"{what} is {ss.noutputs}x{ss.ninputs}, expected SISO or "
                           f"{size}x{size} (dimension mismatch)", name=what,
                           value=(ss.noutputs, ss.ninputs))
    return mats[0], mats[1], mats[2], mats[3]


def _names(x: str | list[str] | tuple[str, ...], what: str) -> tuple[str, ...]:
    names = (x,) if isinstance(x, str) else tuple(x)
    if not names or not all(isinstance(n, str) and n for n in names):
        raise InvalidInput(f"{what} = {x!r}, expected signal names", name=what, value=x)
    return names


def _join(x: str | tuple[str, ...]) -> str:
    return x if isinstance(x, str) else ",".join(x)


def _positive(x: float, what: str) -> float:
    v = float(x)
    if not (math.isfinite(v) and v > 0.0):
        raise InvalidInput(f"{what} = {x!r}, expected a finite value > 0", name=what, value=x)
    return v


@dataclass(frozen=True)
class Requirement(ABC):
    """Base class of the requirements (not used directly).

    Attributes
    ----------
    hard
        Hard (value <= 1 required) or soft (minimised).
    name
        Optional label (default: a description).
    """

    hard: bool = field(default=False, kw_only=True)
    name: str | None = field(default=None, kw_only=True)

    @property
    def label(self) -> str:
        """Readable label."""
        return self.name or self._default_label()

    def _default_label(self) -> str:
        return type(self).__name__

    @abstractmethod
    def compile(self, net: Interconnection) -> GainSpec | PoleSpec | DelaySpec:
        """Resolve the signal names on ``net`` (raise on unknown names)."""

    def _cols(self, net: Interconnection, inputs: tuple[str, ...]) -> list[int]:
        cols = []
        for s in inputs:
            key = f"d:{s}" if s in net.points and s not in net.w_names else s
            cols.append(net.w_index(key, self.label))
        return cols


@dataclass(frozen=True)
class WeightedGain(Requirement):
    """||W_out T_{z w} W_in||_inf <= bound between named signals.

    Parameters
    ----------
    inputs
        External inputs (or analysis points: the disturbance injected there).
    outputs
        Signals (``"-y"`` negates).
    weight_in, weight_out
        Optional python-control weights (SISO: one per channel, or square).
    bound
        The level (value = norm / bound).

    Example
    -------
    >>> WeightedGain("w", "z", bound=2.0).label
    'gain w -> z'
    """

    inputs: str | tuple[str, ...] = ()
    outputs: str | tuple[str, ...] = ()
    weight_in: Any = None
    weight_out: Any = None
    bound: float = 1.0

    def _default_label(self) -> str:
        i, o = _names(self.inputs, "inputs"), _names(self.outputs, "outputs")
        return f"gain {','.join(i)} -> {','.join(o)}"

    def compile(self, net: Interconnection) -> GainSpec:  # noqa: D102
        ins, outs = _names(self.inputs, "inputs"), _names(self.outputs, "outputs")
        cols = self._cols(net, ins)
        rows = np.array([net.row(s, self.label) for s in outs])
        b = _positive(self.bound, f"{self.label}: bound")
        return GainSpec(self.label, self.hard, tuple(cols), rows,
                        _weight(self.weight_in, len(cols), f"{self.label}: weight_in"),
                        _weight(self.weight_out, len(outs), f"{self.label}: weight_out"),
                        1.0 / b, f"{b:g}")


@dataclass(frozen=True)
class Sensitivity(Requirement):
    """Sensitivity S (d_p -> p + d_p) at an analysis point below a template.

    Parameters
    ----------
    point
        Analysis point.
    max_gain
        Biproper SISO template of the maximum gain (value ||S / max_gain||_inf); ``None``:
        ||S||_inf / bound.
    bound
        Extra level (value divided by it).

    Example
    -------
    >>> Sensitivity("u", bound=2.0).label
    'S at u'
    """

    point: str | tuple[str, ...] = ""
    max_gain: Any = None
    bound: float = 1.0

    def _default_label(self) -> str:
        return f"S at {_join(self.point)}"

    def _rows(self, net: Interconnection, k: int) -> FloatArray:
        return net.point_rows(_names(self.point, "point")[k], self.label)[0]

    def compile(self, net: Interconnection) -> GainSpec:  # noqa: D102
        pts = _names(self.point, f"{type(self).__name__}.point")
        rows = np.array([self._rows(net, k) for k in range(len(pts))])
        cols = tuple(net.point_rows(p, self.label)[2] for p in pts)
        b = _positive(self.bound, f"{self.label}: bound")
        w = _weight(self.max_gain, len(pts), f"{self.label}: max_gain", invert=True)
        return GainSpec(self.label, self.hard, cols, rows, None, w, 1.0 / b,
                        "max_gain" if self.max_gain is not None else f"{b:g}")


@dataclass(frozen=True)
class ComplementarySensitivity(Sensitivity):
    """Complementary sensitivity T = I - S (d_p -> -p) at an analysis point below a template.

    Example
    -------
    >>> ComplementarySensitivity("y", bound=1.2).label
    'T at y'
    """

    def _default_label(self) -> str:
        return f"T at {_join(self.point)}"

    def _rows(self, net: Interconnection, k: int) -> FloatArray:
        return net.point_rows(_names(self.point, "point")[k], self.label)[1]


@dataclass(frozen=True)
class Tracking(Requirement):
    """Tracking error r - y below the template E(s) = (peak s + wb dc) / (s + wb), wb = 2/tau.

    Parameters
    ----------
    reference
        External input r.
    output
        Signal y that should follow r.
    response_time
        tau [s], > 0.
    dc_error
        Relative steady-state error allowed (default 1e-3).
    peak_error
        Relative high-frequency error allowed (default 1).

    Example
    -------
    >>> Tracking("r", "y", response_time=1.0).label
    'tracking r -> y'
    """

    reference: str = ""
    output: str = ""
    response_time: float = 1.0
    dc_error: float = 1e-3
    peak_error: float = 1.0

    def _default_label(self) -> str:
        return f"tracking {self.reference} -> {self.output}"

    def compile(self, net: Interconnection) -> GainSpec:  # noqa: D102
        tau = _positive(self.response_time, f"{self.label}: response_time")
        dc = _positive(self.dc_error, f"{self.label}: dc_error")
        pk = _positive(self.peak_error, f"{self.label}: peak_error")
        if dc >= pk:
            raise InvalidInput(f"{self.label}: dc_error = {dc:g} >= peak_error = {pk:g}, "
                               "expected dc_error < peak_error", name="dc_error", value=dc)
        col = self._cols(net, (self.reference,))[0]
        rows = (net.row(self.reference, self.label) - net.row(self.output, self.label))[None]
        wb = 2.0 / tau
        template = control.tf([pk, wb * dc], [1.0, wb])
        return GainSpec(self.label, self.hard, (col,), rows, None,
                        _weight(template, 1, self.label, invert=True), 1.0, "template")


def disk_alpha(gain_margin_db: float | None = None,
               phase_margin_deg: float | None = None) -> float:
    """Balanced disk size alpha giving the gain margin [dB] and phase margin [deg].

    For the balanced disk (skew 0): GM = (2 + alpha) / (2 - alpha), PM = 2 atan(alpha / 2).

    Example
    -------
    >>> round(disk_alpha(6.0, 45.0), 6)
    0.828427
    """
    alphas = [0.0]
    if gain_margin_db is not None:
        g = 10.0 ** (_positive(gain_margin_db, "gain_margin") / 20.0)
        alphas.append(2.0 * (g - 1.0) / (g + 1.0))
    if phase_margin_deg is not None:
        pm = _positive(phase_margin_deg, "phase_margin")
        if pm >= 180.0:
            raise InvalidInput(f"phase_margin = {pm:g}, expected < 180 [deg]", name="phase_margin",
                               value=pm)
        alphas.append(2.0 * math.tan(math.radians(pm) / 2.0))
    return max(alphas)


@dataclass(frozen=True)
class Margins(Requirement):
    """Disk-based margins at an analysis point: alpha_0 ||S + (sigma - 1)/2 I||_inf <= 1.

    Parameters
    ----------
    point
        Analysis point (the loop is broken there).
    gain_margin
        Required disk gain margin [dB] (balanced disk).
    phase_margin
        Required disk phase margin [deg] (balanced disk).
    disk_margin
        Required disk size alpha_0 directly (any skew).
    skew
        sigma: 0 balanced, 1 S-based, -1 T-based.

    Example
    -------
    >>> round(Margins("u", gain_margin=6.0, phase_margin=45.0).alpha, 4)
    0.8284
    """

    point: str | tuple[str, ...] = ""
    gain_margin: float | None = None
    phase_margin: float | None = None
    disk_margin: float | None = None
    skew: float = 0.0

    @property
    def alpha(self) -> float:
        """Required disk size alpha_0."""
        if self.skew != 0.0 and (self.gain_margin is not None or self.phase_margin is not None):
            raise InvalidInput(f"{self.label}: gain/phase margins convert to a disk only for "
                               "skew = 0; give disk_margin for a skewed disk", name="skew",
                               value=self.skew)
        a = disk_alpha(self.gain_margin, self.phase_margin)
        if self.disk_margin is not None:
            a = max(a, _positive(self.disk_margin, f"{self.label}: disk_margin"))
        if a <= 0.0:
            raise InvalidInput(f"{self.label}: no margin given, expected gain_margin, "
                               "phase_margin or disk_margin", name=self.label, value=None)
        return a

    def _default_label(self) -> str:
        return f"margins at {_join(self.point)}"

    def compile(self, net: Interconnection) -> GainSpec:  # noqa: D102
        a = self.alpha
        pts = _names(self.point, "Margins.point")
        rows, cols = [], []
        for p in pts:
            pp, _, col = net.point_rows(p, self.label)
            rows.append(pp + 0.5 * (float(self.skew) - 1.0) * net.row(f"d:{p}", self.label))
            cols.append(col)
        return GainSpec(self.label, self.hard, tuple(cols), np.array(rows), None, None, a,
                        f"1/{a:.4g}")


@dataclass(frozen=True)
class Poles(Requirement):
    """Closed-loop pole location: decay rate, damping and natural frequency limits.

    Value: max over poles of max(min_decay / -Re(p), min_damping / zeta(p),
    ‖p‖ / max_frequency) (<= 1 when met).

    Parameters
    ----------
    min_decay
        Minimum decay rate -Re(p) [1/s] (>= 0).
    min_damping
        Minimum damping ratio zeta = -Re(p) / ‖p‖ (in [0, 1)).
    max_frequency
        Maximum natural frequency ‖p‖ [rad/s].

    Example
    -------
    >>> Poles(min_decay=0.5, min_damping=0.3).label
    'poles'
    """

    min_decay: float = 0.0
    min_damping: float = 0.0
    max_frequency: float = math.inf

    def _default_label(self) -> str:
        return "poles"

    def compile(self, net: Interconnection) -> PoleSpec:  # noqa: D102
        md, mz, mf = float(self.min_decay), float(self.min_damping), float(self.max_frequency)
        if not (math.isfinite(md) and md >= 0.0):
            raise InvalidInput(f"{self.label}: min_decay = {md!r}, expected >= 0",
                               name="min_decay", value=md)
        if not 0.0 <= mz < 1.0:
            raise InvalidInput(f"{self.label}: min_damping = {mz!r}, expected in [0, 1)",
                               name="min_damping", value=mz)
        if not mf > 0.0:
            raise InvalidInput(f"{self.label}: max_frequency = {mf!r}, expected > 0",
                               name="max_frequency", value=mf)
        if md == 0.0 and mz == 0.0 and math.isinf(mf):
            raise InvalidInput(f"{self.label}: no limit given", name=self.label, value=None)
        if math.isfinite(mf) and md >= mf:
            raise InvalidInput(f"{self.label}: min_decay = {md:g} >= max_frequency = {mf:g} "
                               "(contradictory)", name="min_decay", value=(md, mf))
        return PoleSpec(self.label, self.hard, md, mz, mf)


def pole_values(ev: NDArray[np.complex128], spec: PoleSpec) -> FloatArray:
    """Value of a :class:`PoleSpec` for eigenvalues ``ev`` (..., n); (...,)."""
    re = -ev.real
    mag = np.abs(ev)
    with np.errstate(divide="ignore", invalid="ignore"):
        parts = []
        if spec.min_decay > 0.0:
            parts.append(np.where(re > 0, spec.min_decay / re, np.inf))
        if spec.min_damping > 0.0:
            zeta = np.where(mag > 0, re / np.where(mag > 0, mag, 1.0), 1.0)
            parts.append(np.where(zeta > 0, spec.min_damping / zeta, np.inf))
        if math.isfinite(spec.max_frequency):
            parts.append(mag / spec.max_frequency)
    return np.max(np.max(parts, axis=0), axis=-1)


__all__ = [
    "ComplementarySensitivity",
    "GainSpec",
    "Margins",
    "PoleSpec",
    "Poles",
    "Requirement",
    "Sensitivity",
    "Tracking",
    "WeightedGain",
    "disk_alpha",
    "pole_values",
]
