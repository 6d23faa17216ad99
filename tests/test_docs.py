"""The README's opening commands work verbatim on a fresh Debian/Ubuntu machine, and CI runs the
README's test command itself; the tests keep their data in the repository."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def opening_commands() -> list[str]:
    """The command lines of the README's first code block."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = text.split("```bash\n", 1)[1].split("```", 1)[0]
    return [line for line in block.splitlines() if line and not line.startswith("#")]


def test_both_opening_commands_install_into_a_venv():
    commands = opening_commands()
    assert len(commands) == 2 and "grasp-cell reproduce" in commands[0] and "pytest" in commands[1]
    for cmd in commands:
        steps = [s.strip() for s in cmd.split("&&")]
        # Debian's system Python refuses pip install (PEP 668): a venv first, from python3-venv
        assert "python3-venv" in steps[1].split()
        venv, activate = steps.index("python3 -m venv .venv"), steps.index(". .venv/bin/activate")
        pip = next(i for i, s in enumerate(steps) if s.startswith("pip install"))
        assert venv < activate < pip


def test_ci_runs_the_readmes_test_command():
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    pattern = re.search(r"grep -m1 -E '([^']+)' README\.md", ci).group(1)
    found = [c for c in opening_commands() if re.search(pattern, c)]
    assert found == [opening_commands()[1]]
    assert subprocess.run(["bash", "-n", str(ROOT / ".ci" / "run")], check=False).returncode == 0


def test_tests_need_nothing_beside_the_repository():
    """A clone runs every test: no test reads the shared folder beside the clone (its meshes are in tests/fixtures/meshes)."""
    offenders = [p.name for p in (ROOT / "tests").glob("*.py")
                 if re.search(r"""parents\[2\]|parent\.parent\.parent|["']\.\./shared|["']shared["']""",
                              p.read_text(encoding="utf-8"))]
    assert offenders == []
    assert (ROOT / "tests" / "fixtures" / "meshes" / "LICENSE-trimesh-models.md").exists()


# "issue" then a number (a space, "_", "-" or "#" between them, as in a test name), split so that this line does not match
_ISSUE_CITATION = re.compile("[Ii]ssue" + r"[ _-]?#?[0-9]+")


def test_no_comment_docstring_or_test_name_cites_an_issue_number():
    """Comments, docstrings, test names and docs say what they mean: an issue number means
    nothing to a reader without the tracker, and nothing once the tracker moves."""
    found = []
    files = [ROOT / "README.md"] + [p for folder in ("grasp_cell", "tests", "scripts", "docs", "assets", "scenes")
                                    for p in sorted((ROOT / folder).rglob("*"))]
    for path in files:
        if path.suffix in (".py", ".md", ".xml", ".toml") and path.is_file():
            for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
                if _ISSUE_CITATION.search(line):
                    found.append(f"{path.relative_to(ROOT)}:{n}: {line.strip()}")
    assert not found, "\n".join(found)
