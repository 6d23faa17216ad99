"""Mutation score of the modules that hold the paper's rules: a benchmark of the tests' strength,
not CI.

Each module is mutated by mutmut (``pip install mutmut``) against the test files that cover it,
in a scratch copy of the repository (the source tree is never touched), so one module is minutes,
not hours. Prints, per module, the mutants killed / total and the surviving mutants' names;
``--diffs`` also prints each survivor's diff.

    python scripts/mutation.py                       # every module below
    python scripts/mutation.py vision safety --max-children 2 --diffs
    nice -n 10 python scripts/mutation.py --json mutation.json > mutation.txt 2>&1 &

A killed mutant is one some test failed on (or that timed out); a survivor is a change to the code
that every covering test passed. "no tests" mutants are in functions no selected test calls.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# module name -> (source file, the test files that cover it)
MODULES: dict[str, tuple[str, tuple[str, ...]]] = {
    "vision": ("grasp_cell/vision.py", ("tests/test_vision.py", "tests/test_vision_properties.py",
                                        "tests/test_strategies_properties.py")),
    "grading": ("grasp_cell/cell/grading.py", ("tests/test_grading.py",)),
    "safety": ("grasp_cell/grasping/safety.py", ("tests/test_safety.py", "tests/test_safety_properties.py")),
    "features": ("grasp_cell/grasping/features.py", ("tests/test_features.py", "tests/test_features_properties.py")),
    "strategies": ("grasp_cell/grasping/strategies.py",
                   ("tests/test_strategies.py", "tests/test_strategies_properties.py")),
    "learning": ("grasp_cell/grasping/learner/memory.py", ("tests/test_learner.py", "tests/test_learner_properties.py")),
    "calibration": ("grasp_cell/cell/camera/calibration.py",
                    ("tests/test_calibration.py", "tests/test_calibration_properties.py")),
    "mechanics": ("grasp_cell/study/mechanics.py", ("tests/test_mechanics.py", "tests/test_features_properties.py")),
    "quality": ("grasp_cell/benchmarks/quality.py", ("tests/test_quality.py", "tests/test_quality_properties.py")),
}

# exit codes as mutmut records them (mutmut.stats.status_by_exit_code)
KILLED = {1, 3, 36, -24, 24, 152, 255}
SURVIVED = {0}
NO_TESTS = {5, 33}


def _source(module: str) -> Path:
    """The module's file in this tree: a refactoring may move it, so fall back to a search by name."""
    rel = ROOT / MODULES[module][0]
    if rel.exists():
        return rel
    found = sorted((ROOT / "grasp_cell").rglob(Path(MODULES[module][0]).name))
    if not found:
        raise SystemExit(f"mutation: {MODULES[module][0]}: no such module in {ROOT / 'grasp_cell'}")
    return found[0]


def _scratch(module: str, work: Path) -> tuple[Path, list[str]]:
    """A copy of the repository with a [tool.mutmut] section for this module."""
    src = _source(module).relative_to(ROOT).as_posix()
    tests = [t for t in MODULES[module][1] if (ROOT / t).exists()]
    if work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", ".pytest_cache", ".hypothesis")
    for name in ("grasp_cell", "scenes", "assets", "tests"):
        shutil.copytree(ROOT / name, work / name, ignore=ignore)
    cfg = (ROOT / "pyproject.toml").read_text()
    cfg += ("\n[tool.mutmut]\n"
            'source_paths = ["grasp_cell/"]\n'
            f"only_mutate = [{json.dumps(src)}]\n"
            'also_copy = ["scenes/", "assets/"]\n'
            f"pytest_add_cli_args_test_selection = {json.dumps(tests)}\n"
            # the default order, no xdist, hypothesis's fixed profile; stop at the first failure
            'pytest_add_cli_args = ["-p", "no:randomly", "-p", "no:cacheprovider", "-x", "-q"]\n'
            "use_git_change_detection = false\n")
    (work / "pyproject.toml").write_text(cfg)
    return work, tests


def _mutmut(work: Path, env: dict[str, str], *args: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-c", "import sys; from mutmut.__main__ import cli; sys.exit(cli())", *args]
    return subprocess.run(cmd, cwd=work, env=env, capture_output=True, text=True)


def _codes(meta: Path) -> dict[str, int | None]:
    return json.loads(meta.read_text())["exit_code_by_key"] if meta.exists() else {}


def sample_names(names: list[str], n: int | None) -> list[str]:
    """``n`` of ``names`` evenly spread over their sorted order (all of them when n is None)."""
    names = sorted(names)
    if n is None or n >= len(names):
        return names
    step = len(names) / n
    return [names[int(i * step)] for i in range(n)]


def run_module(module: str, work_root: Path, max_children: int, diffs: bool, sample: int | None = None,
               previous: dict | None = None) -> dict:
    """Mutate one module; the counts and the surviving mutants' names (and diffs).

    ``sample``: test that many mutants, evenly spread (None: all). ``previous``: an earlier result
    of this module; only its survivors (and untested ones) are run again, its killed mutants stay
    killed (tests were added since, none removed)."""
    work, tests = _scratch(module, work_root / module)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}  # the scratch copy must win
    env.setdefault("GRASP_CELL_CACHE", str(ROOT / ".cache" / "grasp_cell-tests"))
    env.setdefault("MUJOCO_GL", "osmesa")
    env.setdefault("MPLBACKEND", "Agg")
    src = _source(module).relative_to(ROOT).as_posix()
    meta = work / "mutants" / (src + ".meta")
    t0 = time.perf_counter()
    # generate every mutant (a filter that matches none stops mutmut before testing any)
    proc = _mutmut(work, env, "run", "--max-children", str(max_children), "__generate_only__")
    every = sorted(_codes(meta))
    if not every:
        tail = (proc.stdout + proc.stderr)[-3000:]
        return {"module": module, "source": src, "tests": tests, "error": f"mutmut made no mutants:\n{tail}"}
    if previous is not None:
        chosen = previous["sampled"]
        kept = {k: 1 for k in chosen if k not in previous["survived"] and k not in previous["no_tests"]}
    else:
        chosen, kept = sample_names(every, sample), {}
    missing = [k for k in chosen if k not in every]
    if missing:
        return {"module": module, "source": src, "tests": tests,
                "error": f"{len(missing)} mutants of the earlier run are gone (the code changed), e.g. {missing[0]}"}
    rerun = [k for k in chosen if k not in kept]
    if rerun:
        proc = _mutmut(work, env, "run", "--max-children", str(max_children), *rerun)
    wall = time.perf_counter() - t0
    codes = {**{k: c for k, c in _codes(meta).items() if k in rerun}, **kept}
    killed = sorted(k for k, c in codes.items() if c in KILLED)
    survived = sorted(k for k, c in codes.items() if c in SURVIVED)
    no_tests = sorted(k for k, c in codes.items() if c in NO_TESTS)
    other = sorted(k for k, c in codes.items() if k not in killed + survived + no_tests)
    if rerun and len(other) == len(rerun):
        tail = (proc.stdout + proc.stderr)[-3000:]
        return {"module": module, "source": src, "tests": tests, "error": f"mutmut tested no mutant:\n{tail}"}
    out = {"module": module, "source": src, "tests": tests, "mutants": len(every), "sampled": chosen,
           "total": len(codes), "killed": len(killed), "timeouts": sorted(k for k in killed if codes[k] not in (1, 3)),
           "survived": survived, "no_tests": no_tests, "other": {k: codes[k] for k in other},
           "score": len(killed) / len(codes) if codes else None, "wall_s": round(wall, 1)}
    if diffs:
        out["diffs"] = {name: _mutmut(work, env, "show", name).stdout for name in survived + no_tests}
    return out


def main(argv: list[str] | None = None) -> int:
    """Run the chosen modules one after the other and print the score of each."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("modules", nargs="*", metavar="MODULE",
                    help=f"modules to mutate (default all): {', '.join(MODULES)}")
    ap.add_argument("--max-children", type=int, default=2, help="mutants tested at once (default 2)")
    ap.add_argument("--work", type=Path, default=Path(os.environ.get("TMPDIR", "/tmp")) / "grasp_cell-mutation",
                    help="scratch folder for the copies (default $TMPDIR/grasp_cell-mutation)")
    ap.add_argument("--diffs", action="store_true", help="print each survivor's diff")
    ap.add_argument("--sample", type=int, help="test this many mutants per module, evenly spread (default all)")
    ap.add_argument("--previous", type=Path,
                    help="a --json file of an earlier run: rerun only its survivors, on the same mutants")
    ap.add_argument("--json", type=Path, help="also write the results to this JSON file")
    args = ap.parse_args(argv)
    unknown = [m for m in args.modules if m not in MODULES]
    if unknown:
        ap.error(f"unknown module {unknown[0]!r}: choose from {', '.join(MODULES)}")
    previous = {r["module"]: r for r in json.loads(args.previous.read_text())} if args.previous else {}
    results = []
    for module in args.modules or list(MODULES):
        if args.previous and module not in previous:
            print(f"{module}: not in {args.previous}, skipped", flush=True)
            continue
        r = run_module(module, args.work, args.max_children, args.diffs, args.sample, previous.get(module))
        results.append(r)
        if "error" in r:
            print(f"{module}: {r['error']}", flush=True)
            continue
        print(f"{module:12s} {r['source']:34s} killed {r['killed']:4d}/{r['total']:4d} = {100 * r['score']:5.1f} %"
              f" (of {r['mutants']} mutants; {len(r['timeouts'])} by timeout)"
              f"  survived {len(r['survived'])}  no tests {len(r['no_tests'])}  other {len(r['other'])}"
              f"  ({r['wall_s']:.0f} s; tests: {' '.join(r['tests'])})", flush=True)
        for name in r["survived"] + r["no_tests"]:
            print(f"    {'survived' if name in r['survived'] else 'no tests'}  {name}", flush=True)
            if args.diffs:
                print("\n".join("        " + line for line in r["diffs"][name].splitlines()), flush=True)
        if args.json:
            args.json.write_text(json.dumps(results, indent=1))
    return 0 if all("error" not in r for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
