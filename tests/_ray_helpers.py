"""Helpers of the Ray tests (tests/test_executors.py, tests/test_ray_connect.py): not a test module."""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest


@contextlib.contextmanager
def foreign_ray_cluster(cpus: int = 1):
    """Another Ray instance on this machine (``ray start --head``) that ``RAY_ADDRESS`` points at,
    as a user's own cluster would be: ours must not join it unless ``--address`` says so. Started
    with ``--block`` in its own temp dir so that stopping it stops its processes only (``ray stop``
    would stop every Ray instance on the machine)."""
    temp = Path(tempfile.mkdtemp(prefix="rayf", dir="/tmp"))  # short: Ray's socket paths are limited
    ray_cli = Path(sys.executable).with_name("ray")
    proc = subprocess.Popen([str(ray_cli), "start", "--head", "--block", "--port", "0",
                             f"--num-cpus={cpus}", "--include-dashboard=false", "--disable-usage-stats",
                             f"--temp-dir={temp}"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    address_file = temp / "ray_current_cluster"
    try:
        deadline = time.monotonic() + 300  # a loaded 2-core machine takes minutes
        while not address_file.exists() or not address_file.read_text().strip():
            if proc.poll() is not None or time.monotonic() > deadline:
                pytest.fail(f"ray start --head did not start (exit {proc.poll()})")
            time.sleep(0.5)
        yield address_file.read_text().strip()
    finally:
        try:
            os.killpg(proc.pid, signal.SIGTERM)  # the head and the processes it started, nothing else
            proc.wait(timeout=60)
        except ProcessLookupError:  # it had already exited (the failure above says why)
            pass
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
        shutil.rmtree(temp, ignore_errors=True)
