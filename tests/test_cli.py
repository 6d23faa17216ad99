"""The grasp-cell dispatcher: every command group registers, --help works, user errors are one line."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pytest

from grasp_cell.cli import build_parser, main

COMMANDS = ("render", "move", "objects", "vision", "calibrate", "trial", "study", "experiment", "reproduce",
            "bandit", "realism", "generalize", "benchmark", "leaderboard")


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


def _run(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exc:  # argparse exits
        return int(exc.code)


@pytest.mark.parametrize(("argv", "prog"), [
    (["trial", "--seed", "x"], "grasp-cell trial"),
    (["study", "compare", "--out", "x"], "grasp-cell study compare"),
    (["render", "--camera", "bottom", "--out", "x.png"], "grasp-cell render"),
    (["nosuchcommand"], "grasp-cell"),
])
def test_argparse_errors_are_one_line(argv, prog, capsys: pytest.CaptureFixture[str]) -> None:
    assert _run(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"{prog}: error: ") and "usage:" not in err
    assert err.rstrip().endswith(f"(see {prog} --help)")


def test_study_compare_errors_name_the_subcommand(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:
    assert _run(["study", "compare", "--memory", str(tmp_path / "none.json"), "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err.startswith("grasp-cell study compare: error: --memory")


def test_every_study_subcommand_has_a_description(capsys: pytest.CaptureFixture[str]) -> None:
    study = next(a for a in build_parser()._actions if a.dest == "command").choices["study"]
    assert study.description
    sub = next(a for a in study._actions if a.dest == "study_command")
    for name, parser in sub.choices.items():
        assert parser.description and len(parser.description) > 40, name


def test_a_bad_mujoco_gl_is_one_line_for_every_command(monkeypatch: pytest.MonkeyPatch,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setenv("MUJOCO_GL", "bogus")
    for argv in (["trial"], ["study", "cones"], ["objects"]):
        assert _run(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith(f"grasp-cell {argv[0]}: error: MUJOCO_GL='bogus'")
        assert "egl, osmesa" in err


def test_a_bad_mujoco_gl_is_no_traceback_at_import_time(tmp_path) -> None:
    # a fresh interpreter: the error used to be raised while building the parser, outside main's try
    import os
    import subprocess

    env = {**os.environ, "MUJOCO_GL": "bogus"}
    env.pop("PYOPENGL_PLATFORM", None)
    run = subprocess.run([sys.executable, "-m", "grasp_cell", "trial"], env=env, capture_output=True,
                         text=True, timeout=120, cwd=tmp_path)
    assert run.returncode == 2 and "Traceback" not in run.stderr
    assert run.stderr.count("\n") == 1 and "use one of egl, osmesa" in run.stderr


def test_trial_video_path_is_checked_before_the_trial(tmp_path, monkeypatch: pytest.MonkeyPatch,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    from grasp_cell.cell import control

    def no_trial(*args, **kwargs):
        raise AssertionError("the trial ran before --video was checked")

    monkeypatch.setattr(control, "Trial", no_trial)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    for video, says in ((blocker / "x.mp4", "is a file, not a folder"),
                        ("/proc/no/x.mp4", "cannot create files in /proc"),
                        (tmp_path / "x.gif", "give a file name ending in .mp4")):
        assert _run(["trial", "--video", str(video)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and says in err, err


@pytest.mark.parametrize("argv", [
    ["calibrate", "--file", "{blocker}/c.json"],
    ["study", "strategies", "--out", "{blocker}/s"],
    ["study", "compare", "--memory", "{blocker}", "--out", "{blocker}/s"],
    ["experiment", "1", "--backend", "mechanical", "--out", "{blocker}/e"],
    ["reproduce", "--quick", "--out", "{blocker}/r"],
])
def test_every_output_path_is_checked_first(argv, tmp_path, capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert _run([a.replace("{blocker}", str(blocker)) for a in argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is a file, not a folder" in err, err


def _parsers(parser):
    yield parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for child in action.choices.values():
                yield from _parsers(child)


def test_no_help_prints_a_doubled_percent():
    """Descriptions are not %-formatted by argparse (help strings are): `95%%` showed. The
    --max-cells help gives the memory a cell costs (the documentation's command-line reference is
    this help text, written from the parsers)."""
    parsers = list(_parsers(build_parser()))
    assert len(parsers) > 20
    bad = [p.prog for p in parsers if "%%" in p.format_help()]
    assert bad == []
    experiment = next(p for p in parsers if p.prog.endswith("experiment 2"))
    assert "~1 MB each" in " ".join(experiment.format_help().split())


def test_study_vision_takes_several_profiles_after_one_flag_or_the_flag_repeated(tmp_path, monkeypatch, capsys):
    from grasp_cell.study import vision_stability  # noqa: PLC0415

    seen = []

    def fake(objects, profiles, out, config, progress=True):
        seen.append([p.name for p in profiles])
        md = Path(out) / "v.md"
        md.parent.mkdir(parents=True, exist_ok=True)
        md.write_text("table\n")
        return {"paths": {"md": md}}

    monkeypatch.setattr(vision_stability, "run_vision_study", fake)
    base = ["study", "vision", "--objects", "basic", "--out", str(tmp_path / "v"), "--no-progress"]
    assert main([*base, "--realism", "paper", "harsh"]) == 0
    assert main([*base, "--realism", "paper", "--realism", "harsh"]) == 0
    assert seen == [["paper", "harsh"], ["paper", "harsh"]]
    capsys.readouterr()
    assert main([*base, "--realism", "paper", "paper"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--realism paper: given twice" in err[0], err
