"""Shared by test_checkpoint.py and test_robustness.py: a tiny wheel-rail case and its runs.

The tiny case: the paper config on a short coarse rail, the 0.71 mm particle 33.5 mm
ahead (the wheel reaches it after about 1.5 mm and starts crushing it), a short
preload, 2.5 mm of travel at 10 m/s with a history row every 0.05 mm. About 25,000
steps, 1.5-3 s on one core once numba has compiled.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import yaml

CASE = "size_0.71mm_traction"

#: A coarse, short rail without a particle that settles in a few seconds (the Hertz preload
#: tests; the paper config is in verify), as ``paper_config_with`` overrides.
COARSE = {
    "rail.x_min": -40.0, "rail.x_max": 40.0, "rail.fine_x_min": 20.0, "rail.fine_x_max": 30.0,
    "rail.fine_size": 0.5, "rail.surface_size": 0.5, "rail.depth_size": 8.0,
    "rail.grading_distance": 10.0, "simulation.preload_time": 1.5e-4,
    "simulation.load_ramp_time": 7.5e-5,
}

TINY = {
    "rail": {"x_min": -40.0, "x_max": 45.0, "fine_x_min": 25.0, "fine_x_max": 40.0,
             "fine_size": 0.5, "surface_size": 0.5, "depth_size": 8.0, "grading_distance": 10.0},
    "particles": {"start": 33.5},
    # fixed mass scaling keeps these runs short (about 2.8 times fewer steps than at the
    # physical masses of the paper config): they test the run machinery, not the physics
    "simulation": {"mass_scaling_dt": 2.0e-8,
                   "preload_time": 1.5e-4, "load_ramp_time": 7.5e-5, "preload_tolerance": 0.2,
                   "wheel_speed": 10000.0, "accel_time": 5e-5, "output_interval": 0.05,
                   "snapshot_interval": 0.5},
    "wheel": {"travel": 2.5},
    "robustness": {"checkpoint_interval_steps": 250},
    "convergence": {"cases": []},
    "spread": {"cases": []},
    "analysis": {"animations": []},
}

#: Attributes that may differ between two runs of the same inputs: the wall time, the CF
#: ``history`` (it carries the time the file was written), and the git commit, which
#: another commit to the repository can move while a test runs (the code a checkpoint
#: resumes with is pinned by its source hash instead).
VOLATILE_ATTRS = ("wall_time_s", "history", "git_commit")


def write_tiny_config(root: Path, path: Path, operations=("traction",)) -> Path:
    """The tiny config as YAML at ``path`` (cases: the 0.71 mm particle, ``operations``)."""
    cfg = yaml.safe_load((root / "config" / "config.yaml").read_text())
    for block, values in TINY.items():
        cfg.setdefault(block, {}).update(values)
    cfg["cases"] = [c for c in cfg["cases"]
                    if c["study"] == "size" and c["label"] == "0.71mm"
                    and c["operation"] in operations]
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    return path


def env() -> dict:
    """Environment of a subprocess run: one numba thread (bit-identity needs the same count)."""
    out = dict(os.environ)
    out["NUMBA_NUM_THREADS"] = "1"
    return out


def command(config: Path, output: Path, *extra: str) -> list[str]:
    return [sys.executable, "-m", "sandrepro.cli", "--config", str(config), "run", CASE,
            "-o", str(output), "--no-progress", "--json", *extra]


def run_cli(args: list[str], cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(args, cwd=cwd, capture_output=True, text=True, env=env(),
                          timeout=timeout)


def sandrepro(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return run_cli([sys.executable, "-m", "sandrepro.cli", *args], cwd=cwd)


def differences(a, b) -> list[str]:
    """Names of variables, coordinates and attributes not bit-identical between two datasets.

    NaN equals NaN; :data:`VOLATILE_ATTRS` are left out.
    """
    out = []
    names = set(a.variables) | set(b.variables)
    for name in sorted(names):
        if name not in a.variables or name not in b.variables:
            out.append(f"{name} (missing)")
            continue
        va, vb = a[name].values, b[name].values
        same = va.shape == vb.shape and va.dtype == vb.dtype and (
            np.array_equal(va, vb, equal_nan=True) if va.dtype.kind == "f"
            else np.array_equal(va, vb))
        if not same or not _same_attrs(a[name].attrs, b[name].attrs, ()):
            out.append(name)
    keys = (set(a.attrs) | set(b.attrs)) - set(VOLATILE_ATTRS)
    out += [f"attr {k}" for k in sorted(keys)
            if not _same_attrs(a.attrs, b.attrs, (), only=k)]
    return out


def _same_attrs(a: dict, b: dict, skip, only=None) -> bool:
    keys = [only] if only is not None else sorted(set(a) | set(b))
    for k in keys:
        if k in skip:
            continue
        if k not in a or k not in b:
            return False
        x, y = np.asarray(a[k]), np.asarray(b[k])
        if x.dtype.kind == "f" and y.dtype.kind == "f":
            if not np.array_equal(x, y, equal_nan=True):
                return False
        elif not np.array_equal(x, y):
            return False
    return True


def open_run(path: Path):
    import xarray as xr

    with xr.open_dataset(path) as ds:
        return ds.load()
