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
