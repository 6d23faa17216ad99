"""The documentation site: the README as a landing page, every tutorial's code blocks run, the
command-line reference from the parsers, the site built and looked at in headless Chromium."""

from __future__ import annotations

import importlib.util
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
sys.path.insert(0, str(ROOT / "scripts"))

from cli_reference import MARKER, cli_markdown, commands  # noqa: E402

#: the pages whose every code block runs (the tutorials and getting started)
RUN_PAGES = ["getting-started.md", *sorted(f"tutorials/{p.name}" for p in (DOCS / "tutorials").glob("*.md"))]
FENCE = re.compile(r"^```(\w*)([^\n]*)\n(.*?)^```\s*$", re.S | re.M)
CHROMIUM = Path("/usr/bin/chromium")


def blocks(page: str) -> list[tuple[str, str, str]]:
    """(language, attributes, code) of every fenced block of ``page``."""
    return [(m.group(1), m.group(2).strip(), m.group(3)) for m in FENCE.finditer((DOCS / page).read_text(encoding="utf-8"))]


def page_script(page: str) -> str:
    """One bash script running the page's blocks in order: ``bash`` as written, ``python`` through
    the interpreter running the tests, ``python title="F"`` saved as the file F."""
    out = ["set -euo pipefail",
           'grasp-cell() { PYTHONPATH="$GRASP_ROOT:${PYTHONPATH:-}" "$GRASP_PY" -m grasp_cell "$@"; }',
           'python() { PYTHONPATH="$GRASP_ROOT:${PYTHONPATH:-}" "$GRASP_PY" "$@"; }']
    for k, (lang, attrs, code) in enumerate(blocks(page)):
        title = re.search(r'title="([^"]+)"', attrs)
        if lang == "python" and title:
            out += [f"cat > {title.group(1)} <<'GRASP_EOF'", code.rstrip("\n"), "GRASP_EOF"]
        elif lang == "python":
            out += [f"cat > _block{k}.py <<'GRASP_EOF'", code.rstrip("\n"), "GRASP_EOF",
                    f'echo "--- {page} block {k} (python)"', f"PYTHONPATH=. python _block{k}.py"]
        elif lang == "bash":
            out += [f'echo "--- {page} block {k} (bash)"', code.rstrip("\n")]
        # text: install lines or output, shown and not run (CI runs the install from the README)
    return "\n".join(out) + "\n"


def test_every_tutorial_block_is_one_the_runner_runs():
    """No tutorial block is left out of CI: each is bash or python (text blocks only in
    getting started's install lines, which CI runs from the README)."""
    for page in RUN_PAGES:
        found = blocks(page)
        assert found, page
        langs = {lang for lang, _, _ in found}
        allowed = {"bash", "python"} | ({"text"} if page == "getting-started.md" else set())
        assert langs <= allowed, (page, langs)


def test_the_runner_fails_on_a_broken_block(tmp_path):
    """A block that stops working fails its page: the script stops at the first error."""
    script = "set -euo pipefail\nfalse\necho reached\n"
    r = subprocess.run(["bash", "-c", script], capture_output=True, text=True, check=False)
    assert r.returncode != 0 and "reached" not in r.stdout
    assert page_script(RUN_PAGES[0]).startswith("set -euo pipefail\n")


@pytest.mark.slow
@pytest.mark.smoke
@pytest.mark.parametrize("page", RUN_PAGES)
def test_tutorial_blocks_run(page, tmp_path):
    """Every code block of the page, in order, in an empty folder, at the page's small sizes."""
    needs = re.search(r"<!-- requires: (\w+) -->", (DOCS / page).read_text(encoding="utf-8"))
    if needs and importlib.util.find_spec(needs.group(1)) is None:
        pytest.skip(f"{page} needs {needs.group(1)}, which is not installed")
    env = {**os.environ, "GRASP_ROOT": str(ROOT), "GRASP_PY": sys.executable, "MPLBACKEND": "Agg",
           "MUJOCO_GL": os.environ.get("MUJOCO_GL", "osmesa"), "PYOPENGL_PLATFORM": "osmesa"}
    r = subprocess.run(["bash", "-c", page_script(page)], cwd=tmp_path, env=env, capture_output=True, text=True,
                       timeout=900, check=False)
    assert r.returncode == 0, f"{page}: exit {r.returncode}\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"


def test_cli_reference_covers_every_command():
    """Generated from the parsers: every command and sub-command, with its --help text."""
    from grasp_cell.cli import build_parser

    assert MARKER in (DOCS / "cli.md").read_text(encoding="utf-8")
    text = cli_markdown()
    words = [" ".join(w) for w, _ in commands(build_parser())]
    assert len(words) > 20 and "study vision" in words and "experiment 2" in words
    for w in words:
        assert f"## grasp-cell {w}\n" in text, w
    assert "--train-iterations" in text and "--realism" in text  # options, as --help prints them


def test_readme_is_a_landing_page():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    lines = text.splitlines()
    assert len(lines) <= 120
    long = [line for line in lines if len(line) > 200]
    assert all(line.startswith("apt-get ") for line in long), long  # only the two commands
    links = re.findall(r"\]\(([^)#]+)\)", text)
    assert "docs/img/trial.png" in links
    missing = [p for p in links if not (ROOT / p).exists()]
    assert missing == []
    rows = [line for line in lines if line.startswith("| `grasp-cell ")]
    assert 6 <= len(rows) <= 12


def test_the_picture_is_small_and_redrawn_by_its_script(tmp_path):
    """docs/img/trial.png is what scripts/readme_picture.py draws (a render may differ in a few
    pixels between GL drivers), and small enough for a landing page."""
    from PIL import Image
    from readme_picture import make_picture

    committed = DOCS / "img" / "trial.png"
    assert committed.stat().st_size < 300_000
    new = make_picture(tmp_path / "trial.png")
    a = np.asarray(Image.open(committed).convert("L"), float)
    b = np.asarray(Image.open(new).convert("L"), float)
    assert a.shape == b.shape
    assert np.mean(np.abs(a - b)) < 2.0


def _build_site(dest: Path) -> Path:
    if importlib.util.find_spec("mkdocs") is None or importlib.util.find_spec("mkdocstrings") is None:
        pytest.skip('mkdocs and mkdocstrings are not installed (pip install -e ".[docs]")')
    r = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(dest)], cwd=ROOT,
                       capture_output=True, text=True, timeout=600, check=False)
    assert r.returncode == 0, r.stderr[-4000:]
    return dest


#: appended to a built page: once it has loaded, the page's body says how many images loaded
_IMAGE_PROBE = """<script>window.addEventListener('load', () => {
  const imgs = [...document.images];
  const bad = imgs.filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.getAttribute('src'));
  document.body.setAttribute('data-images', imgs.length + ' ' + bad.length + ' ' + bad.join(','));
});</script>"""


def _chromium(args: list[str], profile: Path) -> subprocess.CompletedProcess[str]:
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             f"--user-data-dir={profile}", "--virtual-time-budget=5000"]
    return subprocess.run([str(CHROMIUM), *flags, *args], capture_output=True, text=True, timeout=120, check=False)


@pytest.mark.skipif(not CHROMIUM.exists(), reason="Chromium is not installed (/usr/bin/chromium: apt-get install chromium)")
@pytest.mark.parametrize("page", ["index.html", "tutorials/policy/index.html"])
def test_pages_render_in_chromium(page, tmp_path):
    """The built landing page and a tutorial, as a person opens them: every image loaded, and
    the screenshot is not blank (many grey levels, not one colour)."""
    from PIL import Image

    site = _build_site(tmp_path / "site")
    html = site / page
    html.write_text(html.read_text(encoding="utf-8").replace("</body>", _IMAGE_PROBE + "</body>"), encoding="utf-8")
    profile = tmp_path / "profile"
    profile.mkdir()
    dom = _chromium(["--dump-dom", html.as_uri()], profile)
    found = re.search(r'data-images="(\d+) (\d+) ?([^"]*)"', dom.stdout)
    assert found, dom.stderr[-2000:]
    n_images, n_bad, bad = int(found.group(1)), int(found.group(2)), found.group(3)
    assert n_bad == 0, bad
    if page == "index.html":
        assert n_images >= 1  # the trial picture
    shot = tmp_path / "shot.png"
    shutil.rmtree(profile)
    profile.mkdir()
    _chromium([f"--screenshot={shot}", "--window-size=1280,1600", html.as_uri()], profile)
    img = np.asarray(Image.open(shot).convert("L"))
    out = os.environ.get("GRASP_SCREENSHOTS")  # keep them to look at
    if out:
        Path(out).mkdir(parents=True, exist_ok=True)
        shutil.copy(shot, Path(out) / (page.replace("/", "_") + ".png"))
    assert img.std() > 10 and len(np.unique(img)) > 50


def test_the_counts_in_the_docs_are_the_codes():
    """Trials per part of the default reproduce (the benchmarks page, from a real run) and objects
    per shipped set (the objects page) against what the code computes."""
    from grasp_cell.cell.objects.sets import load_object_set
    from grasp_cell.report import reproduce as R

    exps = R.experiment_configs(R.REPRODUCE_FULL, "cell")
    cexps = R.experiment_configs(R.REPRODUCE_FULL, "mechanical")
    full = {"experiment1": None, "experiment2": None, "comparison": R.comparison_trials(cexps, R.FULL_SEEDS),
            "generalize": R.generalize_trials(exps["2"], "cell", R.FULL_SEEDS, False)}
    from grasp_cell.experiments.units import plan_units

    for key in ("1", "2"):
        e = exps[key]
        full[f"experiment{key}"] = sum(u.iterations for u in plan_units(e, R.FULL_SEEDS, baseline=True)) * len(e.objects)
    bench = (DOCS / "benchmarks.md").read_text(encoding="utf-8")
    for part, n in full.items():
        assert re.search(rf"^\| {part} \| [\d.]+ s \| {n} \|", bench, re.M), (part, n)
    objects = (DOCS / "objects.md").read_text(encoding="utf-8")
    for name in ("random-train", "random-test"):
        assert f"`{name}` ({len(load_object_set(name))})" in objects, name


def test_the_built_in_board_in_the_docs_is_ranked_from_its_cards():
    """The board on the benchmarking page is the leaderboard of the cards in docs/board/."""
    from docs_board_page import BEGIN, END, board_cards

    from grasp_cell.report.leaderboard import leaderboard, leaderboard_markdown

    text = (DOCS / "policy-benchmark.md").read_text(encoding="utf-8")
    section = text.split(BEGIN, 1)[1].split(END, 1)[0]
    cards = board_cards(DOCS / "board")
    assert len(cards) == 13  # s1-s5, heuristic, learner, designed and four ablations, knn
    assert leaderboard_markdown(leaderboard(cards)) in section
    assert all(f"| {c.stem} |" in section for c in cards)


def test_the_sensitivity_page_is_written_from_its_study():
    from grasp_cell.report.sensitivity import read_study, study_markdown

    study, constants = read_study(DOCS / "sensitivity" / "sensitivity.json")
    body = study_markdown(study, constants).split("\n", 1)[1].lstrip("\n")
    assert body in (DOCS / "sensitivity.md").read_text(encoding="utf-8")
    assert len(study.settings) == 11 and study.seeds >= 5 and set(study.claims) == {"1", "2"}
