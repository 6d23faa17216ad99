"""grasp_cell.cli._args: output-path checks (nothing created) and one-line argparse errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from grasp_cell.cli._args import OneLineParser, check_output_dir, check_output_file, make_parent
from grasp_cell.errors import ConfigError


def test_output_dir_checks_create_nothing(tmp_path: Path) -> None:
    assert check_output_dir(tmp_path / "a" / "b") == tmp_path / "a" / "b"
    assert list(tmp_path.iterdir()) == []
    check_output_dir(tmp_path)  # an existing folder
    (tmp_path / "f").write_text("x")
    with pytest.raises(ConfigError, match="exists and is not a directory"):
        check_output_dir(tmp_path / "f")
    with pytest.raises(ConfigError, match=r"--out .*f/sub: .*f is a file, not a folder"):
        check_output_dir(tmp_path / "f" / "sub")
    with pytest.raises(ConfigError, match="cannot create files in /proc"):
        check_output_dir("/proc/nothing/here")


def test_output_file_checks(tmp_path: Path) -> None:
    out = check_output_file(tmp_path / "new" / "x.png", "--out")
    assert not (tmp_path / "new").exists()
    assert make_parent(out, "--out") == out and (tmp_path / "new").is_dir()
    with pytest.raises(ConfigError, match="--video .*x.gif: give a file name ending in .mp4 or .mkv"):
        check_output_file(tmp_path / "x.gif", "--video", (".mp4", ".mkv"))
    with pytest.raises(ConfigError, match="is a folder; give a file name"):
        check_output_file(tmp_path, "--out")
    (tmp_path / "f").write_text("x")
    with pytest.raises(ConfigError, match="is a file, not a folder"):
        check_output_file(tmp_path / "f" / "deeper" / "x.png", "--overlay")


def test_one_line_parser(capsys: pytest.CaptureFixture[str]) -> None:
    parser = OneLineParser(prog="grasp-cell demo")
    parser.add_argument("--n", type=int, required=True)
    with pytest.raises(SystemExit) as exc:
        parser.parse_args(["--n", "x"])
    assert exc.value.code == 2
    assert capsys.readouterr().err == ("grasp-cell demo: error: argument --n: invalid int value: 'x' "
                                       "(see grasp-cell demo --help)\n")


def test_an_empty_out_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                 capsys: pytest.CaptureFixture[str]) -> None:
    """Regression: ``--out ""`` is Path("."): the command wrote into the current folder."""
    from grasp_cell.cli import main

    with pytest.raises(ConfigError, match=r"^--out '': give a folder name"):
        check_output_dir("")
    with pytest.raises(ConfigError, match=r"^--video '': give a file name"):
        check_output_file("", "--video")
    monkeypatch.chdir(tmp_path)
    for args in (["experiment", "1", "--backend", "mechanical"], ["compare", "1"], ["bandit"],
                 ["study", "strategies"], ["sweep", "--set", "learning.store_grade=90"]):
        assert main([*args, "--out", ""]) == 2, args
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "--out '': give a folder name" in err, (args, err)
    assert list(tmp_path.iterdir()) == []


#: commands that fail on their input after --out was checked: (name, arguments with {o} for --out)
FAILING_AFTER_OUT = [
    ("experiment objects", ["experiment", "2", "--objects", "{t}/bad.toml", "--out", "{o}"]),
    ("experiment baseline policy", ["experiment", "1", "--backend", "mechanical", "--baseline-policy", "nope",
                                    "--out", "{o}"]),
    ("sweep range", ["sweep", "--set", "gripper.force=100", "--out", "{o}"]),
    ("compare unknown second policy", ["compare", "1", "--policies", "learner,nope", "--seeds", "2",
                                       "--iterations", "2", "--out", "{o}"]),
    ("compare policy twice", ["compare", "1", "--policies", "learner,learner", "--out", "{o}"]),
    ("bandit objects", ["bandit", "--objects", "nope", "--out", "{o}"]),
    ("study physics objects", ["study", "physics", "--objects", "nope", "--out", "{o}"]),
    ("study predictors", ["study", "predictors", "--grasps", "{t}/missing.csv", "--out", "{o}"]),
    ("study compare", ["study", "compare", "--memory", "{t}/missing.json", "--out", "{o}"]),
    ("trial video", ["trial", "--object", "nope", "--video", "{o}/v.mp4"]),
    ("render", ["render", "--object", "nope", "--out", "{o}/a.png"]),
]


@pytest.mark.parametrize(("name", "args"), FAILING_AFTER_OUT, ids=[c[0] for c in FAILING_AFTER_OUT])
def test_an_error_leaves_no_out_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str,
                                       args: list[str]) -> None:
    """A command refused on its input leaves no (empty) --out folder behind, and runs
    nothing first (compare ran every policy before an unknown one)."""
    from grasp_cell.cli import main

    (tmp_path / "bad.toml").write_text('[[objects]]\nname = "nope"\n')
    out = tmp_path / "out"
    assert main([a.format(o=out, t=tmp_path) for a in args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert not out.exists(), sorted(p.name for p in out.rglob("*"))
