"""The grasp-cell dispatcher: every command group registers, --help works, user errors are one line."""

from __future__ import annotations

import sys

import pytest

from grasp_cell.cli import build_parser, main

COMMANDS = ("render", "move", "objects", "vision", "calibrate", "trial", "study", "experiment", "reproduce",
            "bandit")


def test_every_command_group_is_registered() -> None:
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert set(COMMANDS) <= set(sub.choices)


@pytest.mark.parametrize("command", COMMANDS)
def test_help_of_every_command(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main([command, "--help"])
    assert exc.value.code == 0
    assert "usage: grasp-cell" in capsys.readouterr().out


def test_a_user_error_is_one_line_with_status_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["vision", "/nonexistent/image.png"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("grasp-cell vision: error:") and "\n" not in err and "image.png" in err


def test_a_closed_pipe_is_no_traceback(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    # the reader went away (`grasp-cell objects --json | head -c 1`): writing raises BrokenPipeError
    class ClosedPipe:
        def write(self, text: str) -> int:
            raise BrokenPipeError(32, "Broken pipe")

        def flush(self) -> None:
            raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(sys, "stdout", ClosedPipe())
    assert main(["objects", "--json"]) == 0
    assert "Traceback" not in capsys.readouterr().err


def test_an_unusable_output_path_is_one_line(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code = main(["study", "cones", "--out", str(blocker / "sub")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "\n" not in err and "Traceback" not in err
