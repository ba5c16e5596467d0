"""The configuration schema of the CLI and the pipeline, all in one place.

Files map onto these frozen dataclasses through the strict TOML reader of
:mod:`overact_pin.config` (unknown keys and wrong types are :class:`ConfigError`). Defaults are
the paper's settings, each citing its section (:mod:`overact_pin.paper`).

- ``tuning.toml`` (``overact-pin tune``, ``identify``, ``view``): :class:`TuningConfig`, tables
  ``[robot]`` (:class:`~overact_pin.robot_spec.RobotSpec`), ``[suite]``, ``[search]``, ``[ga]``;
- ``reproduce.toml`` (``overact-pin reproduce``): :class:`ReproduceConfig`, the same tables plus
  ``[identification]``, ``[design]``, ``[closed_loop]``.

Example
-------
>>> cfg = ReproduceConfig.fast()
>>> cfg.ga.generations, cfg.design.xi, cfg.closed_loop.kw
(3, 0.7, 100.0)
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from pathlib import Path
from typing import Any, Literal, TypeVar

from .._version import __version__
from ..config import from_mapping, load_toml
from ..exceptions import ConfigError
from ..identification import validate_window
from ..paper import GA_GENERATIONS, GA_POPULATION, TEMPLATE_WD, TEMPLATE_XI
from ..robot_spec import RobotSpec

C = TypeVar("C", "TuningConfig", "ReproduceConfig")


def _urdf_relative_to(cfg: C, path: str | os.PathLike[str]) -> C:
    """Return ``cfg`` with a relative ``[robot] urdf`` made relative to the file ``path``."""
    if cfg.robot.urdf is not None and not Path(cfg.robot.urdf).is_absolute():
        urdf = str(Path(path).resolve().parent / cfg.robot.urdf)
        cfg = dataclasses.replace(cfg, robot=dataclasses.replace(cfg.robot, urdf=urdf))
    return cfg


# ---------------------------------------------------------------------- tuning.toml
@dataclasses.dataclass(frozen=True)
class SuiteConfig:
    """The ``[suite]`` table: :class:`~overact_pin.maneuvers.ManeuverSuite` fields but ``q0``.

    A key left out takes the :class:`ManeuverSuite` default (spec §3). The initial
    configuration is the robot's (``[robot] q0``, see
    :meth:`~overact_pin.robot_spec.RobotSpec.initial_configuration`).
    """

    n_directions: int | None = None
    speed: float | None = None
    ts: float | None = None
    saturation_fraction: float | None = None
    t_max: float | None = None
    penalty_time: float | None = None
    reach: float | None = None

    def build(self, robot: Any, q0: Any) -> Any:
        """Return the :class:`~overact_pin.maneuvers.ManeuverSuite` for ``robot`` from ``q0``."""
        from ..maneuvers import ManeuverSuite

        kwargs = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                  if getattr(self, f.name) is not None}
        return ManeuverSuite.for_robot(robot, q0, **kwargs)


@dataclasses.dataclass(frozen=True)
class SearchConfig:
    """The ``[search]`` table: the genetic search space (spec §4).

    Parameters
    ----------
    form
        ``"full"`` (one gene per diagonal entry of Qd and Rd: 2(2n + m)) or ``"tied"`` (one
        gene per block: 6).
    decades
        Half-width of the default log10 bounds around the untuned default of spec §2.
    bounds
        Explicit log10 bounds per gene, e.g. ``"Qd_v1[0]" = [-6.0, -2.0]``.
    """

    form: Literal["full", "tied"] = "full"  # spec §2: the 2(2n + m) diagonal entries
    decades: float = 2.0  # ±2 decades around the untuned default (Stage 3 issue)
    bounds: dict[str, tuple[float, float]] = dataclasses.field(default_factory=dict)


@dataclasses.dataclass(frozen=True)
class GAConfig:
    """The ``[ga]`` table: NSGA-II budget and evaluation (paper §3.2: 10 × 40)."""

    generations: int = GA_GENERATIONS  # paper §3.2
    population: int = GA_POPULATION  # paper §3.2
    seed: int = 0
    workers: int = 1
    dask: str | None = None

    def __post_init__(self) -> None:
        for key, minimum in (("generations", 1), ("population", 2), ("workers", 1)):
            val = getattr(self, key)
            if isinstance(val, bool) or not isinstance(val, int) or val < minimum:
                raise ConfigError(f"ga.{key} = {val!r}, expected an integer >= {minimum}",
                                  key=f"ga.{key}", value=val)


@dataclasses.dataclass(frozen=True)
class TuningConfig:
    """Schema of ``tuning.toml`` (the ``overact-pin tune`` command).

    Example
    -------
    >>> cfg = from_mapping({"ga": {"generations": 3}, "suite": {"n_directions": 12}},
    ...                    TuningConfig)
    >>> cfg.ga.generations, cfg.ga.population, cfg.suite.n_directions
    (3, 40, 12)
    """

    robot: RobotSpec = dataclasses.field(default_factory=RobotSpec)
    suite: SuiteConfig = dataclasses.field(default_factory=SuiteConfig)
    search: SearchConfig = dataclasses.field(default_factory=SearchConfig)
    ga: GAConfig = dataclasses.field(default_factory=GAConfig)

    def settings_hash(self) -> str:
        """Return a hash of every setting that changes the numbers (not workers, dask).

        Example
        -------
        >>> a = TuningConfig(ga=GAConfig(workers=1))
        >>> a.settings_hash() == TuningConfig(ga=GAConfig(workers=2)).settings_hash()
        True
        """
        return _hash_without_evaluator(self)


def _hash_without_evaluator(cfg: TuningConfig | ReproduceConfig) -> str:
    from .._io import to_jsonable

    data = to_jsonable(cfg)
    data["ga"].pop("workers", None)
    data["ga"].pop("dask", None)
    blob = json.dumps({"config": data, "version": __version__}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def load_tuning_config(path: str | os.PathLike[str] | None) -> TuningConfig:
    """Read ``tuning.toml`` (``None`` = every default).

    A relative ``[robot] urdf`` path is taken relative to the config file's folder.
    """
    if path is None:
        return TuningConfig()
    return _urdf_relative_to(load_toml(path, TuningConfig), path)



# ---------------------------------------------------------------------- reproduce.toml
@dataclasses.dataclass(frozen=True)
class IdentificationConfig:
    """The ``[identification]`` table (spec §5)."""

    window: float | tuple[float, float] = 0.9  # fit until the speed falls below 90 % of its peak

    def __post_init__(self) -> None:
        object.__setattr__(self, "window", validate_window(self.window))


@dataclasses.dataclass(frozen=True)
class DesignConfig:
    """The ``[design]`` table: the H∞ specification (paper §5, spec §6)."""

    xi: float = TEMPLATE_XI  # paper §5: template damping
    wd: float = TEMPLATE_WD  # paper §5: template bandwidth [rad/s]
    structure: str = "pi"  # paper §5: one PI per axis ("pid" also available)
    gamma_max: float | None = None  # optional hard performance level
    c_max: str = "fit"  # "fit": c of the worst manoeuvre's fit; "peak": its peak cross-track ratio
    # "small_gain": the paper's design only; "both": also a PI per axis tuned on the coupled
    # 2×2 model (pipeline.design_mimo), compared side by side; "mimo": as "both", and that
    # design drives the headline closed loop
    method: str = "small_gain"

    def __post_init__(self) -> None:
        methods = ("small_gain", "both", "mimo")
        if self.method not in methods:
            raise ConfigError(f"design.method = {self.method!r}, expected one of "
                              f"{', '.join(repr(m) for m in methods)}", key="design.method",
                              value=self.method)
        if self.method != "small_gain" and self.structure != "pi":
            raise ConfigError(f"design.method = {self.method!r} tunes a PI per axis, expected "
                              f"design.structure = 'pi' (got {self.structure!r})",
                              key="design.method", value=self.method)
        if self.c_max not in ("fit", "peak"):
            raise ConfigError(f"design.c_max = {self.c_max!r}, expected 'fit' or 'peak'",
                              key="design.c_max", value=self.c_max)
        for key in ("xi", "wd"):
            val = getattr(self, key)
            if not val > 0:
                raise ConfigError(f"design.{key} = {val!r}, expected > 0", key=key, value=val)


@dataclasses.dataclass(frozen=True)
class ClosedLoopConfig:
    """The ``[closed_loop]`` table (spec §1, §7)."""

    kw: float = 100.0  # spec §1 [resolved]: low-level joint-rate gain [rad/s]
    slope: float | None = None  # ramp slope [m/s]; None = the suite's speed (paper: 1 m/s)
    duration: float | None = None  # [s]; None = 0.9 × the way to the saturation / slope
    model_error: float | None = None  # relative error of every link's mass and inertia in Ĉ
    integrator: str = "RK45"

    def __post_init__(self) -> None:
        for key in ("kw", "slope", "duration"):
            val = getattr(self, key)
            if val is not None and not val > 0:
                raise ConfigError(f"closed_loop.{key} = {val!r}, expected > 0", key=key,
                                  value=val)


@dataclasses.dataclass(frozen=True)
class ReproduceConfig:
    """Schema of the ``reproduce`` config file; defaults are the paper's settings.

    Tables ``[robot]`` (:class:`RobotSpec`), ``[suite]``, ``[search]``, ``[ga]`` (as in
    ``tuning.toml``), ``[identification]``, ``[design]``, ``[closed_loop]``.

    Example
    -------
    >>> cfg = ReproduceConfig.fast()
    >>> cfg.ga.generations, cfg.ga.population, cfg.suite.n_directions
    (3, 12, 12)
    """

    robot: RobotSpec = dataclasses.field(default_factory=RobotSpec)
    suite: SuiteConfig = dataclasses.field(default_factory=SuiteConfig)
    search: SearchConfig = dataclasses.field(default_factory=SearchConfig)
    ga: GAConfig = dataclasses.field(default_factory=GAConfig)
    identification: IdentificationConfig = dataclasses.field(
        default_factory=IdentificationConfig)
    design: DesignConfig = dataclasses.field(default_factory=DesignConfig)
    closed_loop: ClosedLoopConfig = dataclasses.field(default_factory=ClosedLoopConfig)

    @classmethod
    def fast(cls, **tables: Any) -> ReproduceConfig:
        """Return the reduced budget for tests and notebooks.

        3 generations × 12 individuals, 12 directions; ``tables`` override whole tables, e.g.
        ``robot=RobotSpec(...)``.
        """
        base = cls(suite=SuiteConfig(n_directions=12), ga=GAConfig(generations=3, population=12))
        return dataclasses.replace(base, **tables)

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> ReproduceConfig:
        """Read a config file; a relative ``[robot] urdf`` is relative to the file's folder."""
        return _urdf_relative_to(load_toml(path, cls), path)

    @classmethod
    def from_mapping(cls, data: dict[str, Any]) -> ReproduceConfig:
        """Build from a nested mapping (the parsed TOML), rejecting unknown keys."""
        return from_mapping(data, cls)

    def settings_hash(self) -> str:
        """Return a hash of every setting that changes the numbers (not the workers count)."""
        return _hash_without_evaluator(self)


__all__ = [
    "ClosedLoopConfig",
    "DesignConfig",
    "GAConfig",
    "IdentificationConfig",
    "ReproduceConfig",
    "SearchConfig",
    "SuiteConfig",
    "TuningConfig",
    "load_tuning_config",
]
