r"""The tuning checkpoint: the run's own typed state, in a versioned file with no pickle.

A checkpoint file is::

    b"overact_pin tuning checkpoint v2\n"
    one JSON line: {"format": 2, "settings": <settings hash>, "generation": g, "seed": s,
                    "rng_state": <numpy bit-generator state of NSGA-II after generation g>,
                    "sha256": <of the payload>, "bytes": <payload length>}
    the payload: an NPZ archive (no object arrays) of every evaluated individual:
        genes (I, G) float64 [log10], criteria (I, 2) float64 [deg, s],
        feasible (I,) bool, generation (I,) int64

It is written atomically after every generation. Nothing of pymoo is stored: a resume rebuilds
NSGA-II from the seed and replays the stored generations through its public ask/tell interface
(checking that it asks for exactly the stored genes and ends in the stored generator state), so
it continues exactly as an uninterrupted run would and fails loudly if the algorithm changed.
The payload is parsed only after the magic line, the settings hash and the checksum passed.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .._io import atomic_write_bytes
from .._validation import FloatArray
from ..exceptions import CheckpointError
from ..maneuvers import ManeuverSuite
from ..robot import Robot
from .parameters import TuningSpace

#: Version of the checkpoint layout (1 was a pickle of pymoo's algorithm object).
FORMAT_VERSION = 2
_MAGIC = b"overact_pin tuning checkpoint v2\n"
_MAGIC_V1 = b"overact_pin tuning checkpoint v1\n"
_ARRAYS = ("genes", "criteria", "feasible", "generation")


@dataclasses.dataclass(frozen=True, eq=False)
class TuningState:
    """Everything a tuning run has done after ``generation`` generations.

    Attributes
    ----------
    generation
        Generations done (0 = none).
    seed
        Seed of NSGA-II's random generator.
    genes
        log10 genes of every evaluated individual, in evaluation order (I, G).
    criteria
        ``(max deviation [deg], mean time to saturation [s])`` of each (I, 2).
    feasible
        Stability monitor passed and all values finite (I,) (bool).
    born
        Generation in which each was evaluated, from 1 (I,) (int).
    rng_state
        numpy bit-generator state of NSGA-II after the last generation (``{}`` before the
        first): checked when a resume replays the run.

    Example
    -------
    >>> s = TuningState.empty(genes=3, seed=7)
    >>> s = s.append(np.zeros((2, 3)), np.ones((2, 2)), np.array([True, False]),
    ...              rng_state={"k": 1})
    >>> s.generation, s.genes.shape, s.born.tolist()
    (1, (2, 3), [1, 1])
    """

    generation: int
    seed: int
    genes: FloatArray
    criteria: FloatArray
    feasible: np.ndarray
    born: np.ndarray
    rng_state: Mapping[str, Any]

    @classmethod
    def empty(cls, *, genes: int, seed: int) -> TuningState:
        """Return the state before the first generation of a space of ``genes`` genes."""
        return cls(generation=0, seed=int(seed), genes=np.empty((0, genes)),
                   criteria=np.empty((0, 2)), feasible=np.empty(0, dtype=bool),
                   born=np.empty(0, dtype=np.int64), rng_state={})

    def append(self, genes: FloatArray, criteria: FloatArray, feasible: np.ndarray, *,
               rng_state: Mapping[str, Any]) -> TuningState:
        """Return the state after one more generation of individuals (P, G), (P, 2), (P,)."""
        g = self.generation + 1
        return TuningState(
            generation=g, seed=self.seed,
            genes=np.concatenate([self.genes, np.asarray(genes, dtype=np.float64)]),
            criteria=np.concatenate([self.criteria, np.asarray(criteria, dtype=np.float64)]),
            feasible=np.concatenate([self.feasible, np.asarray(feasible, dtype=bool)]),
            born=np.concatenate([self.born, np.full(len(genes), g, dtype=np.int64)]),
            rng_state=dict(rng_state),
        )

    def rows(self, generation: int) -> np.ndarray:
        """Positions of the individuals of one generation (from 1)."""
        return np.flatnonzero(self.born == generation)


def settings_hash(robot: Robot, suite: ManeuverSuite, space: TuningSpace, *,
                  generations: int, population: int, seed: int) -> str:
    """SHA-256 of everything that determines a tuning run's result (not the evaluator).

    Example
    -------
    >>> from overact_pin import Robot
    >>> from overact_pin.tuning import SearchSpace
    >>> robot = Robot.planar_3r()
    >>> suite, space = ManeuverSuite(n_directions=4), SearchSpace.default(robot)
    >>> budget = {"generations": 2, "population": 4, "seed": 0}
    >>> settings_hash(robot, suite, space, **budget) == settings_hash(robot, suite, space, **budget)
    True
    """
    q0 = suite.check_robot(robot)
    y, J, _ = robot.kinematics_batch(q0[None, :])
    fingerprint = {
        "name": robot.name, "n": robot.n, "m": robot.m, "reach": robot.reach,
        "base_output": [float(x) for x in robot.base_output],
        "y_q0": [f"{x:.12e}" for x in y.ravel()], "J_q0": [f"{x:.12e}" for x in J.ravel()],
    }
    # "format": 1 is the settings' own layout (unchanged since checkpoints of format 1), so a
    # run keeps its hash, and reproduce's stage folders stay valid
    settings = {"format": 1, "robot": fingerprint, "suite": suite.to_dict(),
                "space": space.to_dict(), "generations": generations,
                "population": population, "seed": seed, "algorithm": "pymoo NSGA2"}
    text = json.dumps(settings, sort_keys=True, default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def write_checkpoint(path: str | os.PathLike[str], settings: str, state: TuningState) -> Path:
    """Write ``state`` atomically as a checkpoint file of the run whose hash is ``settings``.

    Example
    -------
    >>> import tempfile
    >>> p = Path(tempfile.mkdtemp()) / "run.ckpt"
    >>> _ = write_checkpoint(p, "abc", TuningState.empty(genes=2, seed=0))
    >>> read_checkpoint(p, "abc").genes.shape
    (0, 2)
    """
    if not isinstance(state, TuningState):
        raise CheckpointError(f"state is a {type(state).__name__}, expected a TuningState",
                              path=Path(path))
    buf = io.BytesIO()
    np.savez(buf, genes=state.genes, criteria=state.criteria, feasible=state.feasible,
             generation=state.born)
    payload = buf.getvalue()
    header = {"format": FORMAT_VERSION, "settings": settings, "generation": state.generation,
              "seed": state.seed, "rng_state": state.rng_state,
              "sha256": hashlib.sha256(payload).hexdigest(), "bytes": len(payload)}
    data = _MAGIC + json.dumps(header).encode("utf-8") + b"\n" + payload
    return atomic_write_bytes(path, data)


def read_checkpoint(path: str | os.PathLike[str], settings: str) -> TuningState:
    """Read a checkpoint of the run whose settings hash is ``settings``.

    Raises
    ------
    CheckpointError
        Missing, not a checkpoint, of the old pickled format, corrupted (checksum or
        content), or of another run (settings).
    """
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as e:
        raise CheckpointError(f"cannot read checkpoint {str(p)!r}: {e}", path=p) from e
    if data.startswith(_MAGIC_V1):
        raise CheckpointError(
            f"checkpoint {str(p)!r} has format 1 (a pickle of pymoo's state, written by an older "
            f"overact_pin), this version reads format {FORMAT_VERSION}; delete it or run "
            "without resume", path=p)
    if not data.startswith(_MAGIC):
        raise CheckpointError(f"{str(p)!r} is not an overact_pin tuning checkpoint", path=p)
    head, sep, payload = data[len(_MAGIC):].partition(b"\n")
    try:
        header = json.loads(head.decode("utf-8")) if sep else None
    except (UnicodeDecodeError, ValueError):
        header = None
    keys = {"format", "settings", "generation", "seed", "rng_state", "sha256"}
    if not isinstance(header, dict) or not keys <= set(header):
        raise CheckpointError(f"checkpoint {str(p)!r} is corrupted (unreadable header)", path=p)
    if header["settings"] != settings:
        raise CheckpointError(
            f"checkpoint {str(p)!r} belongs to another run (its settings hash "
            f"{str(header['settings'])[:12]}… differs from this run's {settings[:12]}…: robot, "
            "suite, search space, budget or seed changed); delete it or run without resume",
            path=p,
        )
    if hashlib.sha256(payload).hexdigest() != header["sha256"]:
        raise CheckpointError(f"checkpoint {str(p)!r} is corrupted (checksum mismatch)", path=p)
    try:
        with np.load(io.BytesIO(payload), allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in _ARRAYS}
        state = TuningState(generation=int(header["generation"]), seed=int(header["seed"]),
                            genes=arrays["genes"].astype(np.float64),
                            criteria=arrays["criteria"].astype(np.float64),
                            feasible=arrays["feasible"].astype(bool),
                            born=arrays["generation"].astype(np.int64),
                            rng_state=dict(header["rng_state"]))
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise CheckpointError(f"checkpoint {str(p)!r} cannot be loaded: {e}", path=p) from e
    n = len(state.born)
    if (state.genes.ndim != 2 or state.genes.shape[0] != n or state.criteria.shape != (n, 2)
            or state.feasible.shape != (n,)
            or (n and not 1 <= state.born.min() <= state.born.max() <= state.generation)):
        raise CheckpointError(f"checkpoint {str(p)!r} is corrupted (inconsistent arrays)",
                              path=p)
    return state


__all__ = ["FORMAT_VERSION", "TuningState", "read_checkpoint", "settings_hash",
           "write_checkpoint"]
