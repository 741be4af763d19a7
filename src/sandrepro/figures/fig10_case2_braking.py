"""Fig. 10: fracture of the four particles of Case 2 under braking ("Case 2-2")."""

from __future__ import annotations

from pathlib import Path

from sandrepro.figures.snapshots import draw_snapshot_columns

#: Height over width of each snapshot view (-).
PANEL_ASPECT = 0.22


def draw(case, outputs: list[str | Path], wheel_radius: float = 500.0) -> None:
    """Draw Fig. 10 from the run file of ``number_case2_braking``.

    Parameters
    ----------
    case : xarray.Dataset or None
        Run file with snapshots.
    outputs : list of path
        Files to write (``.png``, ``.pdf``).
    wheel_radius : float
        Wheel radius R (mm).
    """
    draw_snapshot_columns([(case, ["(a)", "(b)", "(c)"])], outputs, wheel_radius, (7.2, 5.4),
                          PANEL_ASPECT, "Fracture of Case 2 under braking (Case 2-2)")
