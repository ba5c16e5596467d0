"""What a C++ library writes to the process's stderr (file descriptor 2), captured.

Pinocchio's URDF parser (urdfdom) prints its own diagnosis to ``std::cerr`` before Pinocchio
raises "The XML stream does not contain a valid URDF model", e.g.::

    Error:   Failed to build tree: child link [b] of joint [j] not found
             at line 262 in /project/urdfdom/urdf_parser/src/model.cpp

Those lines bypass :data:`sys.stderr` (they are written by C++ to the descriptor), so the CLI's
one-line error would come with two extra lines. :func:`captured_stderr` points descriptor 2 at a
temporary file for the duration of a ``with`` block and restores it in ``finally``; the loader
puts the parser's words into its own error message (:func:`parser_message`) and, when the parse
succeeds, writes whatever was captured back to stderr unchanged.

The redirection is process-wide: output of other threads during the block is captured too (the
parse takes milliseconds).
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from collections.abc import Iterator


class Captured:
    """The text written to descriptor 2 inside :func:`captured_stderr` (``text``, after it)."""

    def __init__(self) -> None:
        self.text = ""


@contextlib.contextmanager
def captured_stderr() -> Iterator[Captured]:
    r"""Capture descriptor 2 (C and C++ writes included) into :attr:`Captured.text`.

    If descriptor 2 cannot be duplicated (closed), nothing is captured and the block runs as is.

    Example
    -------
    >>> import os
    >>> with captured_stderr() as out:
    ...     _ = os.write(2, b"from C\n")
    >>> out.text
    'from C\n'
    """
    out = Captured()
    try:
        saved = os.dup(2)
    except OSError:
        yield out
        return
    with tempfile.TemporaryFile() as tmp:
        sys.stderr.flush()
        os.dup2(tmp.fileno(), 2)
        try:
            yield out
        finally:
            sys.stderr.flush()
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            out.text = tmp.read().decode("utf-8", errors="replace")


def parser_message(text: str) -> str:
    r"""Return urdfdom's diagnosis in ``text`` as one line (its source locations dropped).

    Example
    -------
    >>> parser_message("Error:   Failed to build tree: child link [b] of joint [j] not found\n"
    ...                "         at line 262 in /project/urdfdom/urdf_parser/src/model.cpp\n")
    'Failed to build tree: child link [b] of joint [j] not found'
    """
    parts = []
    for line in text.splitlines():
        line = line.strip()
        if not line or line.startswith("at line "):
            continue
        parts.append(line.removeprefix("Error:").strip())
    return "; ".join(parts)


def replay(text: str) -> None:
    """Write captured ``text`` back to descriptor 2 (what the block would have printed)."""
    if text:
        sys.stderr.flush()
        os.write(2, text.encode("utf-8"))


__all__ = ["Captured", "captured_stderr", "parser_message", "replay"]
