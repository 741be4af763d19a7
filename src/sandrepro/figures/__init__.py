"""Paper-style figures: one module per figure, one shared matplotlib style, one registry.

Every figure's ``draw`` takes data (meshes, run files, study datasets) and the output files
and writes each (``.png``, ``.pdf``) atomically. :mod:`~sandrepro.figures.registry` lists the
figures (module, caption, report category, inputs) for the workflow, the report and the tests.
"""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path

from sandrepro.io.atomic import atomic_path

STYLE = Path(__file__).with_name("sandrepro.mplstyle")


@contextmanager
def paper_style():
    """matplotlib (Agg backend) under the shared sandrepro style."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with plt.style.context(str(STYLE)):
        yield plt


def save(fig, outputs: list[str | Path]) -> None:
    """Save ``fig`` to each path (format from its suffix), each atomically."""
    for out in outputs:
        out = Path(out)
        with atomic_path(out) as tmp:
            fig.savefig(tmp, format=out.suffix.lstrip("."))
