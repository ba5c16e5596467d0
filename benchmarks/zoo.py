"""Every fixed-base arm of example-robot-data, out of the box (issue 17): a survey table.

Run: ``python benchmarks/zoo.py [--robots ur5 panda ...] [--json out.json] [--readme]``
(``--rows out.json --readme``: the table of a previous run, without running again).

For each robot of :data:`ZOO`, loaded with the package's defaults (no end-effector frame: the
documented default tip; so100 / so101 with ``fixed_base=True``), the script

1. steps every registered allocator ``STEPS`` times along the first direction of the suite
   (kinematic model, ``q`` integrated by the robot) and records which ones stay finite;
2. runs the default manoeuvre suite with 6 directions (``ManeuverSuite(n_directions=6)``) for
   the pseudo-inverse and the untuned EKF (``"ekf"`` with its default parameters), and records
   how many manoeuvres reach the saturation, why each ended (``end_reason``: the general
   saturation rule, :mod:`overact_pin.open_loop.saturation` — the envelope along d, a joint
   limit, a stall), the largest direction deviation [deg], the largest deviation *away from
   singularities* (over the steps whose two ends have ``σ_min(J) ≥`` :data:`REGULAR_FRACTION`
   × ``σ_min(J(q0))``: the approach to the envelope, where J loses rank, left out), the
   largest deviation of the first step (from q0, far from any singularity) and the mean time to
   saturation [s];
3. records n, m, the end-effector frame and the wall time [s] of loading and of each suite.

A robot that fails is a row with the one-line error instead of numbers. ``--json`` writes the
rows; ``--readme`` rewrites the table between the markers of README.md's robots section (the
numbers in the README come from this run; ``tests/test_zoo_table.py`` ties them to
``tests/data/zoo_table.json``, which ``--json tests/data/zoo_table.json`` regenerates). Wall
times depend on the machine load: they say "seconds", not "faster than".
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

#: The arms of issue 17, item 5, in the order of the README table.
ZOO: tuple[str, ...] = (
    "ur3", "ur3_limited", "ur5", "ur5_limited", "ur10", "ur10_limited", "panda", "kinova",
    "xarm7", "z1", "so100", "so101", "talos_arm", "bravo7_no_ee", "finger_edu", "baxter",
    "tiago_no_hand",
)

#: Robots whose URDF roots the arm on a floating joint: loaded with ``fixed_base=True``.
FIXED_BASE: frozenset[str] = frozenset({"so100", "so101"})

#: Steps of the allocator smoke test.
STEPS = 20

#: Directions of the survey's suite (issue 17: 6).
N_DIRECTIONS = 6

#: "Away from singularities": steps whose configurations keep at least this fraction of the
#: smallest singular value of J at q0 (issue 17 item 5's comparison of the EKF with the pinv).
REGULAR_FRACTION = 0.5

#: The two allocators whose suites are reported.
SUITE_ALLOCATORS: tuple[str, ...] = ("pinv", "ekf")

#: Markers of the generated table in README.md.
BEGIN, END = "<!-- zoo-table:begin -->", "<!-- zoo-table:end -->"

COLUMNS = ("robot", "n", "m", "end effector", "pinv sat.", "pinv dev. [°]", "EKF sat.",
           "EKF dev. [°]", "dev. away from sing. EKF / pinv [°]", "EKF t_sat [s]", "time [s]")

#: Short names of the end reasons in the table's saturation cells ("6/6 (2 lim.)").
SHORT_REASON = {"joint_limit": "lim.", "stall": "stall", "t_max": "t_max", "failed": "failed"}


def load(name: str) -> Any:
    """Load ``name`` with the package's defaults (the robot-loading API of issue 17, item 1)."""
    from overact_pin import Robot

    kwargs: dict[str, Any] = {"fixed_base": True} if name in FIXED_BASE else {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return Robot.from_example_robot_data(name, **kwargs)


def step_allocators(robot: Any, q0: np.ndarray, direction: np.ndarray, *, ts: float,
                    speed: float) -> dict[str, str]:
    """Step every registered allocator; ``{name: "ok" | "non-finite" | error line}``."""
    from overact_pin.allocators import available_allocators
    from overact_pin.allocators.resolve import resolve_allocator

    out: dict[str, str] = {}
    for name in available_allocators():
        try:
            alloc = resolve_allocator(robot, name, ts=ts)
            q = q0.copy()
            alloc.reset(q)
            ok = True
            for _ in range(STEPS):
                qdot = alloc.step(q, speed * direction)
                q = q + ts * qdot
                ok = ok and bool(np.all(np.isfinite(qdot)))
            out[name] = "ok" if ok else "non-finite"
        except Exception as e:  # noqa: BLE001 - a survey records every failure
            out[name] = f"{type(e).__name__}: {str(e).splitlines()[0][:120]}"
    return out


def regular_deviation(robot: Any, res: Any, fraction: float = REGULAR_FRACTION) -> float:
    """Largest deviation [deg] of ``res`` over the steps away from singularities (0 if none).

    A step ``k → k + 1`` counts when ``σ_min(J)`` at both of its configurations is at least
    ``fraction × σ_min(J(q0))`` and the output moved (``|Δy| > MOTION_THRESHOLD``).
    """
    from overact_pin.open_loop import MOTION_THRESHOLD

    s0 = float(np.linalg.svd(robot.jacobian(res.q[0, 0]), compute_uv=False)[-1])
    worst = 0.0
    for i, d in enumerate(res.directions):
        k = int(res.n_steps[i])
        if k == 0:
            continue
        _, J = robot.jacobian_batch(res.q[i, : k + 1])
        sv = np.linalg.svd(J, compute_uv=False)[:, -1]
        dy = np.diff(res.y[i, : k + 1], axis=0)
        norm = np.linalg.norm(dy, axis=1)
        ok = (sv[:-1] >= fraction * s0) & (sv[1:] >= fraction * s0) & (norm > MOTION_THRESHOLD)
        if ok.any():
            cos = float(np.min(dy[ok] @ d / norm[ok]))
            worst = max(worst, float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))))
    return worst


def first_step_deviation(res: Any) -> float:
    """Largest deviation [deg] of the first step of the manoeuvres of ``res`` (0 if none moved)."""
    moved = res.n_steps >= 1
    if not moved.any():
        return 0.0
    dy = res.y[moved, 1] - res.y[moved, 0]
    norm = np.linalg.norm(dy, axis=1)
    cos = np.einsum("ij,ij->i", dy, res.directions[moved]) / np.maximum(norm, 1e-300)
    return float(np.degrees(np.arccos(np.clip(cos.min(), -1.0, 1.0))))


def survey_robot(name: str) -> dict[str, Any]:
    """One row of the survey (see the module docstring); errors become ``row["error"]``."""
    from overact_pin.maneuvers import ManeuverSuite
    from overact_pin.open_loop import evaluate_open_loop

    row: dict[str, Any] = {"robot": name}
    t0 = time.perf_counter()
    try:
        robot = load(name)
        row.update(n=robot.n, m=robot.m, ee_frame=robot.ee_frame,
                   load_s=time.perf_counter() - t0)
        suite = ManeuverSuite(n_directions=N_DIRECTIONS)
        q0 = suite.initial_configuration(robot)
        row["allocators"] = step_allocators(robot, q0, suite.directions(robot.m)[0],
                                            ts=suite.ts, speed=suite.speed)
        for alloc in SUITE_ALLOCATORS:
            t1 = time.perf_counter()
            res = evaluate_open_loop(robot, alloc, suite)
            wall = time.perf_counter() - t1
            row[alloc] = {
                "saturated": int(np.sum(res.reached)),
                "end_reason": res.end_reason.tolist(),
                "rule": res.saturation_rule,
                "directions": int(res.reached.size),
                "max_deviation_deg": res.max_deviation_deg,
                "regular_deviation_deg": regular_deviation(robot, res),
                "first_step_deviation_deg": first_step_deviation(res),
                "mean_time_to_saturation": res.mean_time_to_saturation,
                "feasible": res.feasible,
                "wall_s": wall,
            }
    except Exception as e:  # noqa: BLE001 - a survey records every failure
        row["error"] = f"{type(e).__name__}: {str(e).splitlines()[0][:160]}"
    row["wall_s"] = time.perf_counter() - t0
    return row


def _cell(x: float, digits: int) -> str:
    return f"{x:.{digits}f}"


def _sat_cell(res: dict[str, Any]) -> str:
    """``"k/N"``, then the count of every end but the envelope: ``"6/6 (2 lim.)"``."""
    reasons = list(res.get("end_reason", []))
    extra = [f"{reasons.count(r)} {short}" for r, short in SHORT_REASON.items()
             if reasons.count(r)]
    return f"{res['saturated']}/{res['directions']}" + (f" ({', '.join(extra)})" if extra
                                                        else "")


def format_table(rows: Sequence[dict[str, Any]]) -> str:
    """The README's markdown table of survey rows (between :data:`BEGIN` and :data:`END`)."""
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for r in rows:
        if "error" in r:
            cells = [r["robot"], *(["–"] * (len(COLUMNS) - 2)), _cell(r["wall_s"], 1)]
            cells[3] = "error: " + r["error"].replace("|", "/")
        else:
            p, e = r["pinv"], r["ekf"]
            cells = [r["robot"], str(r["n"]), str(r["m"]), f"`{r['ee_frame']}`",
                     _sat_cell(p), _cell(p["max_deviation_deg"], 1),
                     _sat_cell(e), _cell(e["max_deviation_deg"], 1),
                     f"{_cell(e['regular_deviation_deg'], 1)} / "
                     f"{_cell(p['regular_deviation_deg'], 1)}",
                     _cell(e["mean_time_to_saturation"], 2), _cell(r["wall_s"], 1)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def replace_table(text: str, table: str) -> str:
    """``text`` with the block between :data:`BEGIN` and :data:`END` replaced by ``table``."""
    head, sep, rest = text.partition(BEGIN)
    _, sep2, tail = rest.partition(END)
    if not sep or not sep2:
        raise ValueError(f"README has no {BEGIN} … {END} block")
    return f"{head}{BEGIN}\n{table}\n{END}{tail}"


def read_table(text: str) -> str:
    """The table between :data:`BEGIN` and :data:`END` of ``text`` (stripped)."""
    return text.partition(BEGIN)[2].partition(END)[0].strip()


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", nargs="*", default=list(ZOO))
    parser.add_argument("--json", type=Path, default=None, help="write the rows here")
    parser.add_argument("--readme", action="store_true", help="rewrite README.md's zoo table")
    parser.add_argument("--rows", type=Path, default=None,
                        help="format the rows a previous --json run wrote instead of running")
    args = parser.parse_args(argv)
    rows = [] if args.rows is None else json.loads(args.rows.read_text(encoding="utf-8"))
    for name in (args.robots if args.rows is None else []):
        row = survey_robot(name)
        rows.append(row)
        bad = {k: v for k, v in row.get("allocators", {}).items() if v != "ok"}
        print(f"{name}: " + (row.get("error") or
              f"n={row['n']} m={row['m']} ee={row['ee_frame']} "
              + " ".join(f"{a}: {row[a]['saturated']}/{row[a]['directions']} "
                         f"dev {row[a]['max_deviation_deg']:.1f}° "
                         f"t {row[a]['mean_time_to_saturation']:.2f}s" for a in SUITE_ALLOCATORS)
              + (f" failing allocators {bad}" if bad else ""))
              + f" [{row['wall_s']:.1f} s]", flush=True)
    print()
    print(format_table(rows))
    if args.json is not None:
        _atomic_write(args.json, json.dumps(rows, indent=1, sort_keys=True) + "\n")
    if args.readme:
        readme = Path(__file__).resolve().parents[1] / "README.md"
        _atomic_write(readme, replace_table(readme.read_text(encoding="utf-8"),
                                            format_table(rows)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
