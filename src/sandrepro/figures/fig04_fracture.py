"""Fig. 4: fracture of a single particle, (a)-(c) traction and (d)-(f) braking.

Three snapshots per operation (first contact, fracture stage, end of travel), triangles
coloured by fragment, with the wheel arc and the rail top.
"""

from __future__ import annotations

from pathlib import Path

from sandrepro.figures.histories import display_label
from sandrepro.figures.snapshots import draw_snapshot_columns

#: Height over width of each snapshot view (-).
PANEL_ASPECT = 0.42


def draw(traction_case, braking_case, outputs: list[str | Path],
         wheel_radius: float = 500.0) -> None:
    """Draw Fig. 4 from two per-case run files of the same particle.

    Parameters
    ----------
    traction_case, braking_case : xarray.Dataset or None
        Run files (:func:`sandrepro.analysis.datasets.read_case`) with snapshots; None draws an
        empty column.
    outputs : list of path
        Files to write (``.png``, ``.pdf``).
    wheel_radius : float
        Wheel radius R (mm).
    """
    case = traction_case if traction_case is not None else braking_case
    name = display_label("size", case.attrs.get("label", "")) if case is not None else ""
    columns = [(traction_case, ["(a) traction", "(b) traction", "(c) traction"]),
               (braking_case, ["(d) braking", "(e) braking", "(f) braking"])]
    draw_snapshot_columns(columns, outputs, wheel_radius, (7.2, 5.2), PANEL_ASPECT,
                          f"Fracture of a single particle {name}".strip())
