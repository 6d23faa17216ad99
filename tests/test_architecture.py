"""The package's layer order (docs/architecture.md, "Layers") holds: every import of a grasp_cell
module goes to its own layer or a lower one, and no module imports itself back through others;
no public function takes more than ten parameters.

Imports are read with :mod:`ast`, so function-level (lazy) imports and ``TYPE_CHECKING`` imports
count like the others."""

from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import pkgutil
import re
import types
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "grasp_cell"
DOC = ROOT / "docs" / "architecture.md"


def modules(package: Path = PACKAGE) -> dict[str, Path]:
    """Every module of the package by dotted name (a package by its ``__init__``)."""
    out = {}
    for p in sorted(package.rglob("*.py")):
        parts = p.relative_to(package.parent).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = p
    return out


def imports(name: str, path: Path, known: set[str]) -> set[str]:
    """The grasp_cell modules ``name`` imports (``from pkg import mod`` names the module ``mod``)."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name if path.name == "__init__.py" else name.rpartition(".")[0]
                for _ in range(node.level - 1):
                    base = base.rpartition(".")[0]
                target = f"{base}.{node.module}" if node.module else base
            else:
                target = node.module or ""
            for a in node.names:
                sub = f"{target}.{a.name}"
                found.add(sub if sub in known else target)
    return {m for m in found if m == "grasp_cell" or m.startswith("grasp_cell.")}


def import_graph(package: Path = PACKAGE) -> dict[str, set[str]]:
    """module -> the package modules it imports (itself excluded)."""
    mods = modules(package)
    known = set(mods)
    return {m: {d for d in imports(m, p, known) if d != m} for m, p in mods.items()}


def read_layers(doc: Path = DOC) -> list[tuple[str, list[str]]]:
    """The ```layers block of the architecture doc: (layer, module prefixes), lowest first."""
    m = re.search(r"```layers\n(.*?)```", doc.read_text(encoding="utf-8"), re.S)
    assert m, f"{doc}: no ```layers block"
    out = []
    for line in m.group(1).splitlines():
        if line.strip():
            layer, _, prefixes = line.partition(":")
            out.append((layer.strip(), prefixes.split()))
    return out


def layer_of(module: str, layers: list[tuple[str, list[str]]]) -> int | None:
    """The index of the layer whose longest prefix matches ``module`` (None: unlisted)."""
    best: tuple[int, int] | None = None
    for i, (_, prefixes) in enumerate(layers):
        for p in prefixes:
            if module == p or module.startswith(p + "."):
                if best is None or len(p) > best[0]:
                    best = (len(p), i)
    return None if best is None else best[1]


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The import cycles: strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in graph:
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def violations(graph: dict[str, set[str]], layers: list[tuple[str, list[str]]]) -> list[str]:
    """Each import against the layer order, and each module in no layer, as one line."""
    bad = []
    for m, deps in sorted(graph.items()):
        lm = layer_of(m, layers)
        if lm is None:
            bad.append(f"{m}: in no layer of docs/architecture.md")
            continue
        for d in sorted(deps):
            ld = layer_of(d, layers)
            if ld is not None and ld > lm:
                bad.append(f"{m} ({layers[lm][0]}) imports {d} ({layers[ld][0]}), a higher layer")
    return bad


def test_no_import_cycles() -> None:
    assert cycles(import_graph()) == []


def test_imports_follow_the_layer_order() -> None:
    assert violations(import_graph(), read_layers()) == []


def test_every_layer_prefix_names_a_module() -> None:
    mods = set(modules())
    stale = [p for _, prefixes in read_layers() for p in prefixes
             if p not in mods and not any(m.startswith(p + ".") for m in mods)]
    assert stale == []


@pytest.mark.parametrize("graph, layers, expected", [
    ({"grasp_cell.a": {"grasp_cell.b"}, "grasp_cell.b": {"grasp_cell.a"}}, None, "cycle"),
    ({"grasp_cell.low": {"grasp_cell.high"}, "grasp_cell.high": set()},
     [("low", ["grasp_cell.low"]), ("high", ["grasp_cell.high"])], "higher layer"),
    ({"grasp_cell.new": set()}, [("low", ["grasp_cell.low"])], "in no layer"),
])
def test_the_checks_catch_what_they_are_for(graph, layers, expected) -> None:
    if layers is None:
        assert cycles(graph) == [["grasp_cell.a", "grasp_cell.b"]]
    else:
        assert expected in " ".join(violations(graph, layers))


def test_lazy_and_relative_imports_count(tmp_path: Path) -> None:
    pkg = tmp_path / "grasp_cell"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "a.py").write_text("def f():\n    from . import b\n    from grasp_cell import top\n")
    (pkg / "sub" / "b.py").write_text("")
    (pkg / "top.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import grasp_cell.sub.a\n")
    g = import_graph(pkg)
    assert g["grasp_cell.sub.a"] == {"grasp_cell.sub.b", "grasp_cell.top"}
    assert g["grasp_cell.top"] == {"grasp_cell.sub.a"}
    assert cycles(g) == [["grasp_cell.sub.a", "grasp_cell.top"]]


def _layout_modules(text: str) -> set[str]:
    """The modules docs/architecture.md's layout block names, as paths under grasp_cell/: a
    line's names (before the two spaces that start its description), in the folder its indent
    puts it in."""
    block = text.split("## Layout", 1)[1].split("```", 2)[1]
    named: set[str] = set()
    folders: list[tuple[int, str]] = []
    for line in block.splitlines():
        if not line.strip():
            continue
        indent = len(line) - len(line.lstrip())
        names = re.split(r"\s{2,}", line.strip(), maxsplit=1)[0]
        folders = [(i, f) for i, f in folders if i < indent]
        if names.endswith("/"):
            folders.append((indent, names))
            continue
        where = "".join(f for _, f in folders)
        for name in re.split(r",\s*", names):
            if name.endswith(".py"):
                named.add(where + name)
    return named


def test_the_layout_lists_every_module() -> None:
    doc = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    named = _layout_modules(doc)
    modules = {str(p.relative_to(ROOT)) for p in (ROOT / "grasp_cell").rglob("*.py")
               if p.name != "__init__.py" or p.parent.name == "cli"}
    assert not sorted(modules - named), "modules missing from docs/architecture.md's layout"
    assert not sorted(named - modules), "the layout names modules that do not exist"


def test_the_architecture_pages_code_runs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Every python block of docs/architecture.md runs as written (in a temporary folder)."""
    doc = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", doc, flags=re.S)
    assert blocks
    monkeypatch.chdir(tmp_path)
    for code in blocks:
        exec(compile(code, "docs/architecture.md", "exec"), {"__name__": "__docs__"})


# ---- signatures ------------------------------------------------------------------------------------

#: the most parameters a public function or method of the package takes (self / cls not counted)
MAX_PARAMETERS = 10


def _public_functions(module: types.ModuleType) -> list[tuple[str, Callable[..., Any]]]:
    """The module's own public functions, and the public methods and ``__init__`` of its own
    public classes; ``__init__`` s a dataclass writes are left out (their fields are the value's)."""
    out: list[tuple[str, Callable[..., Any]]] = []
    for name, obj in vars(module).items():
        if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
            continue
        if inspect.isfunction(obj):
            out.append((name, obj))
        elif inspect.isclass(obj):
            for attr, member in vars(obj).items():
                if isinstance(member, (staticmethod, classmethod)):
                    member = member.__func__
                if not inspect.isfunction(member) or (attr.startswith("_") and attr != "__init__"):
                    continue
                if attr == "__init__" and dataclasses.is_dataclass(obj) and member.__code__.co_filename == "<string>":
                    continue  # written by @dataclass
                out.append((f"{name}.{attr}", member))
    return out


def long_signatures(module: types.ModuleType, limit: int = MAX_PARAMETERS) -> list[str]:
    """``module.function (n)`` for each public function or method of more than ``limit``
    parameters (``self`` and ``cls`` not counted)."""
    found = []
    for qual, fn in _public_functions(module):
        n = sum(p not in ("self", "cls") for p in inspect.signature(fn).parameters)
        if n > limit:
            found.append(f"{module.__name__}.{qual} ({n})")
    return found


def test_no_public_function_takes_more_than_ten_parameters() -> None:
    """A run is one value (RunSpec, Execution): no public function or method of the package takes
    more than ten parameters. Modules of an extra that is not installed are skipped."""
    import grasp_cell
    from grasp_cell.errors import MissingExtraError

    found, imported = [], 0
    for info in pkgutil.walk_packages(grasp_cell.__path__, "grasp_cell."):
        if info.name == "grasp_cell.__main__":
            continue  # running it is the CLI
        try:
            module = importlib.import_module(info.name)
        except (ImportError, MissingExtraError):
            continue  # an optional extra (gymnasium, ray, mujoco_warp) is missing
        imported += 1
        found += long_signatures(module)
    assert imported > 50
    assert not found, f"more than {MAX_PARAMETERS} parameters: {', '.join(found)}"


def test_the_signature_check_catches_a_long_one() -> None:
    module = types.ModuleType("grasp_cell_probe")

    def wide(a, b, c, d, e, f, g, h, i, j, k):  # (eleven)
        return a

    class Wide:
        def method(self, a, b, c, d, e, f, g, h, i, j, k):  # (self and eleven)
            return a

        def narrow(self, a, b, c, d, e, f, g, h, i, j):  # (self and ten)
            return a

    @dataclasses.dataclass
    class Fields:
        a: int = 0
        b: int = 0
        c: int = 0
        d: int = 0
        e: int = 0
        f: int = 0
        g: int = 0
        h: int = 0
        i: int = 0
        j: int = 0
        k: int = 0

    for obj in (wide, Wide, Fields):
        obj.__module__ = module.__name__
        setattr(module, obj.__name__, obj)
    assert long_signatures(module) == ["grasp_cell_probe.wide (11)", "grasp_cell_probe.Wide.method (11)"]
