"""What the CMG cluster's ``reproduce`` run writes: its slews, laws, figures and stage files.

Plain names only (no computation), shared by :mod:`~overact_pin.pipeline.cluster` (which runs
the stages), :mod:`~overact_pin.pipeline.cluster_report` (which writes the figures) and
:mod:`~overact_pin.pipeline.folder` (which records the files of each stage).

Example
-------
>>> stage_stems("closed_loop")[:2]
('slew_30deg_ekf', 'slew_30deg_pinv')
"""

from __future__ import annotations

#: The slews of the closed-loop stage, by name (defined in :data:`.cluster.SLEWS`).
SLEW_NAMES = ("slew_30deg", "singular_slew")
#: Steering laws side by side: the tuned allocator (the EKF of the tuning stage), then the
#: pseudo-inverse and the SR inverse with dither (Wie–Bailey–Heiberg defaults, spec/cmg.md).
LAWS = ("ekf", "pinv", "sr_dither")

#: The figures of the cluster's run and their captions (the paper's figure numbers).
CLUSTER_FIGURES = {
    "fig5_pareto.png": "Fig 5: genetic tuning of the EKF on the momentum output, every "
                       "individual and the Pareto front",
    "fig6_open_loop.png": "Fig 6: deviation and time to saturation per 3-D direction (chosen "
                          "point)",
    "fig8_identification.png": "Fig 8: identified t1, t2 and c of allocator + gimbal loops per "
                               "direction",
    "fig9_worst_manoeuvre.png": "Fig 9: the worst-deviation step against the model",
    "fig11_attitude_design.png": "Fig 11: the attitude PD's requirements against their bounds",
    "fig12_slew_30deg.png": "Fig 12: the 30° slew, EKF vs pseudo-inverse vs SR dither",
    "fig12_singular_slew.png": "Fig 12: the slew through the internal singularity, EKF vs "
                               "pseudo-inverse vs SR dither",
}


def slew_stem(slew: str, law: str) -> str:
    """File stem of one saved slew run in the run folder (e.g. ``"slew_30deg_pinv"``)."""
    return f"{slew}_{law}"


def stage_stems(name: str) -> tuple[str, ...]:
    """Return the file stems (each saved as ``.json`` + ``.npz``) of the cluster's stage ``name``.

    The design's own JSON (``design.json``) has no NPZ; its tuner result is
    ``design_tuner.json/.npz`` (see :func:`stage_files`).
    """
    return {
        "tuning": ("tuning",),
        "open_loop": ("open_loop", "open_loop_default"),
        "identification": ("identification",),
        "design": ("design_tuner",),
        "closed_loop": tuple(slew_stem(s, law) for s in SLEW_NAMES for law in LAWS),
    }[name]


def stage_files(name: str) -> tuple[str, ...]:
    """Return the files (relative to the run folder) the cluster's stage ``name`` saves."""
    files = tuple(f"{stem}{ext}" for stem in stage_stems(name) for ext in (".json", ".npz"))
    return ("design.json", *files) if name == "design" else files


#: Every file of a cluster run's stages.
CLUSTER_STAGE_FILES: tuple[str, ...] = tuple(
    f for name in ("tuning", "open_loop", "identification", "design", "closed_loop")
    for f in stage_files(name))

__all__ = ["CLUSTER_FIGURES", "CLUSTER_STAGE_FILES", "LAWS", "SLEW_NAMES", "slew_stem",
           "stage_files", "stage_stems"]
