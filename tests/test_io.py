"""grasp_cell._io: atomic writes leave either the old file or the new one, never a part."""

from __future__ import annotations

import os

import pytest

from grasp_cell import _io


def test_write_atomic_text_and_bytes(tmp_path):
    p = _io.write_atomic(tmp_path / "sub" / "a.txt", "héllo\n")
    assert p.read_bytes() == "héllo\n".encode()
    _io.write_atomic(p, b"\x00\x01")
    assert p.read_bytes() == b"\x00\x01"
    assert sorted(f.name for f in p.parent.iterdir()) == ["a.txt"]
    # the mode a plain open() gives (mkstemp's own is 0600)
    umask = os.umask(0)
    os.umask(umask)
    assert p.stat().st_mode & 0o777 == 0o666 & ~umask


def test_write_atomic_keeps_old_file_when_replace_fails(tmp_path, monkeypatch):
    p = _io.write_atomic(tmp_path / "a.json", "old")

    def fail(*args: object) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(OSError, match="disk full"):
        _io.write_atomic(p, "new")
    assert p.read_text() == "old"
    assert sorted(f.name for f in tmp_path.iterdir()) == ["a.json"]


def test_csv_text_quotes_and_line_ends():
    assert _io.csv_text([("a", "b,c"), (1, 2.5)]) == 'a,"b,c"\r\n1,2.5\r\n'
    assert _io.csv_text([("x",)], "\n") == "x\n"


def test_figure_png_is_a_png(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(1, 1))
    ax.plot([0, 1], [0, 1])
    p = _io.figure_png(fig, tmp_path / "f.png", dpi=20)
    plt.close(fig)
    assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(f.name for f in tmp_path.iterdir()) == ["f.png"]
