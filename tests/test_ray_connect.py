"""Connecting to Ray: a private instance unless --address names a cluster, a one-line error when
nothing is there, Ctrl-C while ray.init hangs. These tests need no Ray instance of this process
running, so they live apart from tests/test_executors.py's module-scoped instance (whatever the
order the tests run in: pytest -p randomly, -n 2)."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from _ray_helpers import foreign_ray_cluster

from grasp_cell.errors import ConfigError
from grasp_cell.experiments.executors import make_executor

try:
    import ray
except ImportError:  # the [ray] extra is not installed
    ray = None

needs_ray = pytest.mark.skipif(ray is None, reason='Ray is not installed (pip install -e ".[ray]")')


def same_bytes(a, b, names):
    for name in names:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


@needs_ray
def test_address_with_nothing_there_is_one_line_before_ray_init(tmp_path, monkeypatch, capsys):
    """Regression: ``--address 127.0.0.1:1`` made Ray retry the GCS for minutes; a TCP probe of the
    head says in one line that nothing is there, before ray.init, and writes no folder."""
    from grasp_cell.cli import main
    from grasp_cell.experiments.ray_executor import probe_head

    def no_init(*a, **k):
        raise AssertionError("ray.init called")

    monkeypatch.setattr(ray, "init", no_init)
    with pytest.raises(ConfigError, match=r"^--address 127.0.0.1:1: no Ray cluster there: connection refused$"):
        with make_executor("ray", address="127.0.0.1:1"):
            pass
    out = tmp_path / "run"
    assert main(["experiment", "1", "--backend", "mechanical", "--executor", "ray", "--address", "127.0.0.1:1",
                 "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no Ray cluster there" in err and not out.exists()
    monkeypatch.setenv("RAY_ADDRESS", "127.0.0.1:1")  # auto finds that address: probed too
    with pytest.raises(ConfigError, match=r"^--address auto: no Ray cluster there \(the head 127.0.0.1:1\)"):
        probe_head("auto")
    with pytest.raises(ConfigError, match="not 'auto' or HOST:PORT"):
        probe_head("localhost")


@needs_ray
def test_ctrl_c_ends_a_hanging_ray_connect(tmp_path):
    """Regression: while ray.init retries a GCS that never answers (a port that accepts but is not
    Ray), SIGINT used to be ignored until kill -9; now it ends the process at once."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    port = srv.getsockname()[1]
    proc = subprocess.Popen([sys.executable, "-m", "grasp_cell", "experiment", "1", "--backend", "mechanical",
                             "--executor", "ray", "--address", f"127.0.0.1:{port}", "--out", str(tmp_path / "run"),
                             "--no-progress"], stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 180
        lines = []
        for line in proc.stderr:  # Ray logs this line when it starts to connect
            lines.append(line)
            if "Connecting to existing Ray cluster" in line or time.monotonic() > deadline:
                break
        assert any("Connecting to existing Ray cluster" in x for x in lines), lines
        time.sleep(2)  # inside ray.init's retries
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=15) != 0
        assert not (tmp_path / "run").exists()
    finally:
        if proc.poll() is None:
            proc.kill()
        srv.close()


@needs_ray
def test_no_address_starts_a_private_instance_beside_a_foreign_one(tmp_path, capsys):
    """With another Ray instance named by RAY_ADDRESS (and so found by a bare
    ``ray.init()``), ``--executor ray`` without ``--address`` starts its own instance of
    ``--workers`` CPUs instead of joining it (or failing on ``num_cpus``)."""
    from grasp_cell.cli import main

    assert not ray.is_initialized()
    with foreign_ray_cluster(cpus=1) as foreign, pytest.MonkeyPatch.context() as mp:
        mp.setenv("RAY_ADDRESS", foreign)
        seen = {}
        executor = make_executor("ray", workers=2)
        with executor:
            seen["cpus"] = ray.cluster_resources()["CPU"]
            seen["gcs"] = ray.get_runtime_context().gcs_address
        assert seen["cpus"] == 2 and seen["gcs"] != foreign, seen
        assert not ray.is_initialized()
        args = ["experiment", "1", "--backend", "mechanical", "--sessions", "1", "--iterations", "3",
                "--baseline-iterations", "2", "--seeds", "2", "--no-progress"]
        assert main([*args, "--out", str(tmp_path / "local")]) == 0
        assert main([*args, "--executor", "ray", "--workers", "2", "--out", str(tmp_path / "ray")]) == 0
        assert "(Ray, a local instance: 2 CPU(s))" in capsys.readouterr().out
    same_bytes(tmp_path / "local", tmp_path / "ray", ("trials.csv", "summary.json"))


_CLIENT = """import sys, ray
try:
    ray.init(address=sys.argv[1], log_to_driver=False)
    print("CONNECTED", ray.cluster_resources().get("CPU"))
except Exception as exc:
    print("REFUSED", type(exc).__name__)
"""


@needs_ray
def test_a_client_without_the_token_is_refused_by_the_local_instance(tmp_path):
    """The local instance's GCS listens on every interface: another user (another HOME, so no
    ~/.ray/auth_token), with Ray's token authentication on or off on its side, runs nothing."""
    assert not ray.is_initialized()
    with make_executor("ray", workers=1):
        gcs = ray.get_runtime_context().gcs_address
        assert ray.get(ray.remote(lambda: 1).remote()) == 1  # the driver has the token
        for mode in ("token", "disabled", None):
            env = {k: v for k, v in os.environ.items() if not k.startswith("RAY_")}
            env["HOME"] = str(tmp_path / f"other-{mode}")
            if mode is not None:
                env["RAY_AUTH_MODE"] = mode
            run = subprocess.run([sys.executable, "-c", _CLIENT, gcs], env=env, capture_output=True, text=True,
                                 check=False, timeout=300)
            assert run.stdout.strip().splitlines()[-1] == "REFUSED AuthenticationError", (mode, run.stdout[-500:])


@needs_ray
def test_a_local_instance_without_token_authentication_is_refused(tmp_path):
    """Ray reads RAY_AUTH_MODE once per process: a user's RAY_AUTH_MODE=disabled would start an
    instance that runs any client's code, so the command refuses, one line, before any instance."""
    env = {**os.environ, "RAY_AUTH_MODE": "disabled", "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    env.pop("RAY_ADDRESS", None)
    run = subprocess.run([sys.executable, "-m", "grasp_cell", "experiment", "1", "--backend", "mechanical",
                          "--sessions", "1", "--iterations", "1", "--baseline-iterations", "1", "--seeds", "1",
                          "--executor", "ray", "--no-progress", "--out", str(tmp_path / "x")],
                         env=env, capture_output=True, text=True, timeout=300, check=False)
    err = run.stderr.strip().splitlines()
    assert run.returncode == 2 and len(err) == 1 and "RAY_AUTH_MODE='disabled'" in err[0], run.stderr[-800:]
    assert not (tmp_path / "x" / "trials.csv").exists()


@needs_ray
def test_a_ray_without_token_authentication_is_refused():
    from grasp_cell.experiments.ray_executor import MIN_RAY, check_ray_version  # noqa: PLC0415

    assert MIN_RAY == (2, 59)
    for old in ("2.9.0", "2.58.1"):
        with pytest.raises(ConfigError, match=rf"Ray {old} has no token authentication.*ray>=2\.59"):
            check_ray_version(old)
    for new in ("2.59.0", "2.61.0", "3.0.0.dev0"):
        check_ray_version(new)


@needs_ray
def test_the_cell_experiment_starts_its_local_ray_instance(tmp_path: Path) -> None:
    """Regression: the command imported the cell's modules, CoACD's library before MuJoCo's, and
    then Ray's GCS client aborted the process ("std::regex_error: Invalid range in brace
    expression") as the local instance started."""
    argv = [sys.executable, "-m", "grasp_cell", "experiment", "2", "--executor", "ray", "--workers", "1",
            "--iterations", "1", "--baseline-iterations", "0", "--objects", "basic", "--out", str(tmp_path / "e"),
            "--no-progress"]
    r = subprocess.run(argv, cwd=Path(__file__).resolve().parents[1], capture_output=True, text=True, timeout=600,
                       check=False)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "Ray, a local instance" in r.stdout
