"""Which rows of the end-effector frame's position the robot controls (its output selection).

Example
-------
>>> from overact_pin.robot.output import OUTPUT_ROWS
>>> OUTPUT_ROWS["xy"]
(0, 1)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Literal

from ..exceptions import InvalidInput, UnknownName

OutputSpec = Literal["xy", "position"] | Sequence[int]

#: Output selections by name: rows of the frame's linear (position) part.
OUTPUT_ROWS: dict[str, tuple[int, ...]] = {"xy": (0, 1), "position": (0, 1, 2)}

#: Output names that build an output object on the end-effector frame
#: (:func:`overact_pin.robot.general.named_output`): the frame's full pose (m = 6) or its
#: orientation error (m = 3).
NAMED_OUTPUTS = ("orientation", "pose")


def _check_output_name(output: Any) -> None:
    """Refuse an unknown output name or a bad row selection (before a slow model load)."""
    if not (isinstance(output, str) and output in NAMED_OUTPUTS):
        _output_rows(output)


def _output_rows(output: Any) -> tuple[int, ...]:
    if isinstance(output, str):
        if output not in OUTPUT_ROWS:
            valid = sorted([*OUTPUT_ROWS, *NAMED_OUTPUTS])
            raise UnknownName(
                f"unknown output {output!r}; expected one of {valid} or a list of "
                "rows in {0, 1, 2}",
                name=output,
                valid=valid,
            )
        return OUTPUT_ROWS[output]
    try:
        rows = tuple(int(r) for r in output)
    except (TypeError, ValueError) as e:
        raise InvalidInput(f"output = {output!r}, expected 'xy', 'position' or a list of rows",
                           name="output", value=output) from e
    if not rows or len(set(rows)) != len(rows) or any(r not in (0, 1, 2) for r in rows):
        raise InvalidInput(
            f"output rows {list(rows)} invalid: expected distinct rows in {{0, 1, 2}}",
            name="output", value=output,
        )
    return rows

