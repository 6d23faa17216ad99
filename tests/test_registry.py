"""The one registry type: unknown names list the valid ones, as one line, for every registry."""

from __future__ import annotations

import pytest

from grasp_cell.errors import ConfigError
from grasp_cell.registry import Registry


def test_unknown_name_lists_the_valid_ones() -> None:
    r = Registry("--colour", {"red": 1, "green": 2}, hint=", or give an RGB triple")
    assert r["green"] == 2 and "red" in r and "blue" not in r and list(r) == ["red", "green"]
    with pytest.raises(ConfigError) as exc:
        r["blue"]
    assert str(exc.value) == "--colour 'blue': choose one of red, green, or give an RGB triple"
    assert type(exc.value) is ConfigError  # exactly: a Ray task re-raises it as itself
    assert r.get("blue") is None and r.get("red") == 1 and r.setdefault("red", 9) == 1


def test_entries_can_be_added_and_removed(monkeypatch) -> None:
    r: Registry[int] = Registry("x", {"a": 1})
    r["b"] = 2
    assert r.names() == ("a", "b") and len(r) == 2
    del r["a"]
    assert dict(r) == {"b": 2} and r.pop("z", 0) == 0
    with pytest.raises(ConfigError, match="choose one of b"):
        r.pop("z")
    monkeypatch.setitem(r, "c", 3)
    assert r["c"] == 3


@pytest.mark.parametrize("lookup, message", [
    ("grasp_cell.grasping.policies:make_policy('nope')", "policy 'nope': choose one of s1, s2, s3, s4, s5, f1f2"),
    ("grasp_cell.grasping.strategies:get_strategy('s9')", "strategy 's9': choose one of s1, s2, s3, s4, s5"),
    ("grasp_cell.experiments.registry:get_entry('9')", "experiment '9': choose one of 1, 2"),
    ("grasp_cell.experiments.worlds:world_factory('gpu')", "--backend 'gpu': choose one of cell, mechanical"),
    ("grasp_cell.experiments.executors:make_executor('dask')", "--executor 'dask': choose one of local, ray"),
    ("grasp_cell.cell.objects.lookup:get_object('teacup')", "unknown object 'teacup': choose one of box, cylinder, o1"),
    ("grasp_cell.cell.objects.catalogue:object_names('nine')", "unknown object set 'nine': choose one of basic, experiment1"),
])
def test_every_registry_names_the_valid_entries(lookup: str, message: str) -> None:
    import importlib

    module, _, call = lookup.partition(":")
    fn, _, arg = call.partition("(")
    with pytest.raises(ConfigError) as exc:
        getattr(importlib.import_module(module), fn)(eval(arg.rstrip(")")))
    assert str(exc.value).startswith(message) and "\n" not in str(exc.value)
