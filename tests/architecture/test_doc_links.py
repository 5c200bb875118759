"""Every link of the docs leads to a file of the repository: a reader of a clone (or of the
repository's web page) never meets a path outside it or a page that moved away."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
LINK = re.compile(r"\]\(([^)\s]+)\)")
DOCS = sorted([ROOT / "README.md", *ROOT.glob("docs/**/*.md"), *ROOT.glob("demos/*.md"),
               *ROOT.glob("lessons/*.md")])


def test_every_relative_link_resolves_inside_the_repository() -> None:
    broken = []
    for doc in DOCS:
        text = doc.read_text()
        for target in LINK.findall(text):
            if re.match(r"[a-z]+:", target) or target.startswith("#"):
                continue  # a web address, or a heading of the same page
            path = (doc.parent / target.split("#", 1)[0]).resolve()
            if not path.is_relative_to(ROOT) or not path.exists():
                broken.append(f"{doc.relative_to(ROOT)}: ({target})")
        for outside in re.findall(r"`(\.\./[^`]*)`", text):  # a quoted path leaving the docs
            path = (doc.parent / outside).resolve()
            if not path.is_relative_to(ROOT) or not path.exists():
                broken.append(f"{doc.relative_to(ROOT)}: `{outside}` is not in the repository")
    assert len(DOCS) > 10
    assert broken == []
