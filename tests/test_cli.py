"""The sandrepro command line: cases, mesh counts as JSON, one-line errors."""

import json
import subprocess
import sys


def sandrepro(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "sandrepro.cli", *args], capture_output=True, text=True, cwd=cwd
    )


def test_cases_lists_every_configured_case(root):
    out = sandrepro("cases", cwd=root)
    assert out.returncode == 0
    names = [line.split()[0] for line in out.stdout.splitlines()]
    assert len(names) == 21 and names[0] == "size_0.71mm_traction"


def test_mesh_particle_json_counts(root, tmp_path):
    out = sandrepro(
        "mesh", "particle", "--diameter", "1.0", "--json", "-o", str(tmp_path / "p.inp"), cwd=root
    )
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert abs(data["n_triangles"] / 179 - 1) < 0.05
    assert data["n_nodes"] == 3 * data["n_triangles"]
    assert data["n_cohesive"] > data["n_triangles"]
    assert (tmp_path / "p.inp").stat().st_size > 0


def test_mesh_particle_axes_and_size(root):
    out = sandrepro("mesh", "particle", "--axes", "1.8", "0.6", "--size", "0.2", "--json", cwd=root)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["n_triangles"] < 186 / 2


def test_mesh_case_json_counts(root):
    out = sandrepro("mesh", "case", "number_case3_traction", "--json", cwd=root)
    data = json.loads(out.stdout)
    assert data["n_particles"] == 8 and abs(data["n_triangles"] / 736 - 1) < 0.05


def test_unknown_case_is_one_line_and_nonzero(root):
    out = sandrepro("mesh", "case", "size_9mm_traction", cwd=root)
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and "unknown case" in out.stderr
    assert "Traceback" not in out.stderr


def test_bad_config_is_one_line_and_nonzero(root, tmp_path):
    text = (root / "config" / "config.yaml").read_text().replace("particle: 0.5", "particle: 1.5")
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    out = sandrepro("--config", str(bad), "cases", cwd=root)
    assert out.returncode == 2
    assert out.stderr.strip() == ("sandrepro: config error: friction.particle = 1.5: must be <= 1")


def test_unwritable_output_is_one_line(root):
    out = sandrepro("mesh", "particle", "--diameter", "1", "-o", "/nonexistent/dir/p.vtu", cwd=root)
    assert out.returncode == 2 and "does not exist" in out.stderr and "Traceback" not in out.stderr


def test_negative_diameter_is_refused(root):
    out = sandrepro("mesh", "particle", "--diameter", "-1", cwd=root)
    assert out.returncode == 2 and "must be > 0" in out.stderr
