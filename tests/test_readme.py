"""The README's two quick-start commands and .ci/run stay in step."""

import re


def _quick_start_commands(readme: str) -> list[str]:
    section = readme.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```bash\n(.*?)```", section, flags=re.S)
    return [line.strip() for b in blocks for line in b.strip().splitlines() if line.strip()]


def test_readme_has_exactly_two_quick_start_commands(root):
    cmds = _quick_start_commands((root / "README.md").read_text())
    assert len(cmds) == 2
    assert any(c.endswith("snakemake --cores 2") for c in cmds)
    assert any("pytest" in c for c in cmds)


def test_ci_runs_the_readme_test_command_exactly(root):
    cmds = _quick_start_commands((root / "README.md").read_text())
    test_cmd = next(c for c in cmds if "pytest" in c)
    ci_lines = [
        line.strip()
        for line in (root / ".ci" / "run").read_text().splitlines()
        if line.strip() and not line.lstrip().startswith("#")
    ]
    assert test_cmd in ci_lines
