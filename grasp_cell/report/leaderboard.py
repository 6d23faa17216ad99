"""The leaderboard: benchmark cards of one protocol ranked, with CIs and tests against the best.

:func:`leaderboard` reads cards (``card.json`` files, or folders holding one, searched below a
folder), refuses a card that does not validate or that another protocol made (its name, sha256
or size overrides: one line naming the difference), ranks the policies by the protocol's score
(mean and 95 % CI over seeds) and tests each against the best: a paired t-test over seeds where
both cards have the same seeds of the same run seed (the same trials), else Welch's; the p-values
Holm-corrected over the comparisons. ``board.md`` and ``board.png``. :func:`run_board` runs a
board's cards (``grasp-cell benchmark --board``) and ranks them.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from grasp_cell._io import figure_png, write_atomic
from grasp_cell.errors import ConfigError
from grasp_cell.experiments.executors import Executor
from grasp_cell.experiments.spec import Execution
from grasp_cell.grasping.policies import make_policy
from grasp_cell.report.benchmark import Protocol, load_protocol, read_card, run_benchmark, slug

__all__ = ["BUILTIN_BOARD", "find_cards", "holm", "leaderboard", "leaderboard_markdown", "run_board"]


def find_cards(paths: Sequence[str | os.PathLike[str]]) -> list[Path]:
    """The card.json files ``paths`` name: a file, or every card.json below a folder."""
    found: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            cards = sorted(p.rglob("card.json"))
            if not cards:
                raise ConfigError(f"{p}: no card.json in this folder or below it")
            found += cards
        elif p.exists():
            found.append(p)
        else:
            raise ConfigError(f"{p}: no such card or folder")
    return list(dict.fromkeys(found))


def holm(p: Sequence[float]) -> list[float]:
    """Holm's step-down adjustment of the p-values ``p`` (NaN kept NaN, not counted)."""
    idx = [i for i, v in enumerate(p) if math.isfinite(v)]
    m = len(idx)
    out = [math.nan] * len(p)
    running = 0.0
    for rank, i in enumerate(sorted(idx, key=lambda i: p[i])):
        running = max(running, min(1.0, (m - rank) * p[i]))
        out[i] = running
    return out


def _difference(a: dict[str, Any], b: dict[str, Any]) -> str | None:
    pa, pb = a["protocol"], b["protocol"]
    for key in ("name", "sha256"):
        if pa[key] != pb[key]:
            return f"protocol {key} {pa[key]} vs {pb[key]}"
    if pa["overrides"] != pb["overrides"]:
        return f"size overrides {json.dumps(pa['overrides'])} vs {json.dumps(pb['overrides'])}"
    for key in ("world", "baseline", "run_seed"):
        if a[key] != b[key]:
            return f"{key} {a[key]} vs {b[key]}"
    return None


def _test(a: dict[str, Any], b: dict[str, Any]) -> tuple[str, float]:
    from scipy import stats  # noqa: PLC0415

    x = np.asarray([np.nan if v is None else v for v in a["score"]["per_seed"]], float)
    y = np.asarray([np.nan if v is None else v for v in b["score"]["per_seed"]], float)
    if len(x) < 2 or len(y) < 2:
        return "none", math.nan
    if len(x) == len(y):
        d = x - y
        if np.allclose(d, d[0]):  # no variance of the differences: undefined unless there are none
            return "paired t", 1.0 if np.allclose(d, 0.0) else math.nan
        return "paired t", float(stats.ttest_rel(x, y).pvalue)
    if np.std(x) == 0 and np.std(y) == 0:
        return "Welch t", 1.0 if x[0] == y[0] else math.nan
    return "Welch t", float(stats.ttest_ind(x, y, equal_var=False).pvalue)


def leaderboard(paths: Sequence[str | os.PathLike[str]], out: str | os.PathLike[str] | None = None
                ) -> dict[str, Any]:
    """Rank the cards ``paths`` name; write ``out`` (board.md) and its figure (board.png beside
    it) when given. Returns the board (its rows, best first)."""
    files = find_cards(paths)
    cards = [(f, read_card(f)) for f in files]
    if not cards:
        raise ConfigError("leaderboard: give one or more cards or folders")
    ref_file, ref = cards[0]
    for f, c in cards[1:]:
        diff = _difference(ref, c)
        if diff is not None:
            raise ConfigError(f"{f}: another protocol than {ref_file}'s ({diff}); a board ranks cards of one protocol")
    policies = [c["policy"] for _, c in cards]
    twice = sorted({p for p in policies if policies.count(p) > 1})
    if twice:
        raise ConfigError(f"leaderboard: {', '.join(twice)}: more than one card of the same policy")
    ranked = sorted(cards, key=lambda fc: -(fc[1]["score"]["mean"] if fc[1]["score"]["mean"] is not None else -1e9))
    best = ranked[0][1]
    tests = [_test(c, best) for _, c in ranked[1:]]
    adjusted = holm([p for _, p in tests])
    rows = []
    for i, (f, c) in enumerate(ranked):
        first = next(iter(c["seen"]))
        row = {"rank": i + 1, "policy": c["policy"], "card": str(f), "seeds": c["seeds"], "score": c["score"],
               "seen": c["seen"][first]["success"], "unseen_frozen": c["unseen"][first]["frozen"]["success"],
               "unseen_learning": c["unseen"][first]["learning"]["success"], "mpph": c["efficiency"]["mpph"],
               "machine": c["machine"]["cpu"]}
        if i:
            test, p = tests[i - 1]
            row.update({"test": test, "p": p if math.isfinite(p) else None,
                        "p_holm": adjusted[i - 1] if math.isfinite(adjusted[i - 1]) else None})
        rows.append(row)
    board = {"protocol": ref["protocol"], "baseline": ref["baseline"], "best": best["policy"], "rows": rows,
             "realism": next(iter(ref["seen"]))}
    if out is not None:
        out = Path(out)
        write_atomic(out, leaderboard_markdown(board) + "\n")
        plot_board(board, out.with_suffix(".png"))
    return board


def _ci(m: dict[str, Any] | None, fmt: str = ".1f") -> str:
    if m is None or m.get("mean") is None:
        return "–"
    return f"{m['mean']:{fmt}} ± {m['ci95'] or 0.0:{fmt}}"


def leaderboard_markdown(board: dict[str, Any]) -> str:
    """The ranked table as Markdown."""
    pr = board["protocol"]
    note = "" if not pr["overrides"] else f" Sizes overridden: {json.dumps(pr['overrides'])}."
    lines = [f"**Leaderboard**, protocol {pr['name']} (sha256 `{pr['sha256'][:16]}…`).{note}", "",
             f"| rank | policy | seeds | score [%] | seen [%] ({board['realism']}) | unseen frozen [%] | "
             f"unseen learning [%] | simulated MPPH | vs {board['best']}: test | p | p (Holm) |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in board["rows"]:
        def p(key: str, r: dict[str, Any] = r) -> str:
            v = r.get(key)
            return "–" if v is None else format(v, ".3g")

        lines.append(f"| {r['rank']} | {r['policy']} | {r['seeds']} | {_ci(r['score'])} | {_ci(r['seen'])} | "
                     f"{_ci(r['unseen_frozen'])} | {_ci(r['unseen_learning'])} | {_ci(r['mpph'], '.0f')} | "
                     f"{r.get('test', 'best')} | {p('p')} | {p('p_holm')} |")
    lines += ["", "Mean ± 95 % CI over seeds. Score: the protocol's mean success over seen, unseen frozen and "
              "unseen learning under every realism profile. Each policy is tested against the best on the "
              "per-seed scores (paired where both cards ran the same seeds, else Welch), two-sided; p (Holm): "
              "adjusted over the comparisons."]
    return "\n".join(lines)


def plot_board(board: dict[str, Any], path: Path) -> Path:
    """board.png: each policy's score with its CI, best on top."""
    from matplotlib.figure import Figure  # noqa: PLC0415

    rows = board["rows"]
    fig = Figure(figsize=(7, 1.2 + 0.4 * len(rows)), layout="constrained")
    ax = fig.subplots()
    y = np.arange(len(rows))[::-1]
    means = [np.nan if r["score"]["mean"] is None else r["score"]["mean"] for r in rows]
    errs = [r["score"]["ci95"] or 0.0 for r in rows]
    ax.barh(y, means, xerr=errs, capsize=3, color=["C0" if i == 0 else "0.6" for i in range(len(rows))])
    ax.set_yticks(y, [r["policy"] for r in rows], fontsize=8)
    ax.set_xlim(0, 105)
    ax.set_xlabel("score: mean success [%] (95% CI over seeds)")
    ax.grid(axis="x", alpha=0.3)
    ax.set_title(f"protocol {board['protocol']['name']}", fontsize=9)
    return figure_png(fig, path, dpi=110)


# ---- a board of policies ----------------------------------------------------------------------------

#: The built-in board: the paper's heuristics, its learner and baseline, section 5.4's design and
#: its ablations, and the generic k-NN bandit.
BUILTIN_BOARD = ("s1", "s2", "s3", "s4", "s5", "heuristic", "learner", "designed", "designed-no-knowledge",
                 "designed-no-search", "designed-no-memory", "designed-no-recognition", "knn")


def run_board(policies: Sequence[str], out: str | os.PathLike[str], protocol: Protocol | None = None, *,
              seeds: int | None = None, execution: Execution | None = None,
              executor: Executor | None = None) -> dict[str, Any]:
    """Run (or resume) one card per policy into ``out/<policy>/`` and rank them into
    ``out/board.md`` (and board.png). The baseline's runs are made once, in the baseline's own
    card folder (``out/s5/``), and read by every other card: each card has the bytes it would
    have alone, apart from its wall times. Returns the board."""
    pr = protocol or load_protocol()
    names = list(dict.fromkeys(policies))
    if not names:
        raise ConfigError("benchmark board: give one or more policies")
    for name in names:  # every name checked before anything runs
        make_policy(name)
    out = Path(out)
    base = out / slug(pr.baseline)
    order = [pr.baseline, *(n for n in names if n != pr.baseline)]
    for name in order:
        run_benchmark(name, out / slug(name), pr, seeds=seeds, execution=execution, executor=executor,
                      baseline_from=base)
    keep = set(names)
    return leaderboard([out / slug(n) / "card.json" for n in order if n in keep], out / "board.md")
