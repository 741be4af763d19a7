"""Paper-style figures: one module per figure, one shared matplotlib style.

Every figure function takes data (meshes, datasets) and an output stem and
writes ``<stem>.png`` and ``<stem>.pdf`` atomically.
"""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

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
    """Save ``fig`` to each path (format from its suffix) under a temporary name, then rename."""
    for out in outputs:
        out = Path(out)
        out.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{out.stem}.", suffix=out.suffix, dir=out.parent)
        os.close(fd)
        try:
            fig.savefig(tmp, format=out.suffix.lstrip("."))
            os.chmod(tmp, 0o644)
            os.replace(tmp, out)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
