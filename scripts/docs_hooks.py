"""MkDocs hooks of the documentation site (mkdocs.yml ``hooks``): the command-line reference is
written from the argparse parsers at build time, so it cannot drift from ``grasp-cell --help``."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from cli_reference import MARKER, cli_markdown


def on_page_markdown(markdown: str, page: Any, config: Any, files: Any) -> str:
    """Replace :data:`cli_reference.MARKER` by the generated reference."""
    return markdown.replace(MARKER, cli_markdown()) if MARKER in markdown else markdown
