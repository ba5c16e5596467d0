"""Every figure of overact_pin (matplotlib), kept apart from the computations.

Result objects' ``.plot()`` methods delegate here. Each function takes the result (and an
optional matplotlib ``Axes`` or ``Figure``), draws, and returns the ``Figure``; nothing is shown
or saved here (the CLI and pipeline save figures with :func:`save_figure`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def _pyplot() -> Any:
    """Import pyplot lazily, on a non-interactive backend when there is no display."""
    if not os.environ.get("DISPLAY") and matplotlib.get_backend().lower() not in ("agg", "pdf"):
        try:
            matplotlib.use("Agg")
        except Exception:  # noqa: BLE001 - a backend already in use stays
            pass
    import matplotlib.pyplot as plt

    return plt


def new_figure(nrows: int = 1, ncols: int = 1, **kwargs: Any) -> tuple[Figure, Any]:
    """Return ``(fig, axes)`` from :func:`matplotlib.pyplot.subplots` with tight layout."""
    plt = _pyplot()
    kwargs.setdefault("layout", "constrained")
    return plt.subplots(nrows, ncols, **kwargs)


def save_figure(fig: Figure, path: str | os.PathLike[str], *, dpi: int = 120) -> Path:
    """Save ``fig`` as PNG atomically and close it; return the path."""
    import io

    from ._io import atomic_write_bytes

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    _pyplot().close(fig)
    return atomic_write_bytes(path, buf.getvalue())


# --- Stage 1: robot ---------------------------------------------------------------------------

# --- Stage 2: allocators / kinematic simulation -----------------------------------------------

# --- Stage 3: open loop and tuning (paper Fig 5, 6) -------------------------------------------

# --- Stage 4: identification and H-infinity (paper Fig 8, 9, 11) ------------------------------

# --- Stage 5: closed loop (paper Fig 12) ------------------------------------------------------
