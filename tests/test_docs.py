"""The documentation: the mkdocs site builds with --strict (broken links, missing anchors, pages left
out of the nav and docstring references all fail it), the API reference holds every public name of
polypat with its docstring, and the README stays short and links to pages that exist."""

from __future__ import annotations

import html
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import polypat

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("site")
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    proc = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
        env=env,
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-5000:]
    return out


def _text(markup: str) -> str:
    """Visible text of an HTML fragment, whitespace collapsed."""
    return " ".join(html.unescape(re.sub(r"<[^>]+>", " ", markup)).split())


def _words(text: str) -> list[str]:
    return re.findall(r"[A-Za-z0-9]+", text)


def test_api_reference_has_every_public_name_with_its_docstring(site):
    page = (site / "reference" / "api" / "index.html").read_text(encoding="utf-8")
    ids = set(re.findall(r'id="([^"]+)"', page))
    text = _words(_text(page))
    joined = " ".join(text)
    for name in polypat.__all__:
        if name == "__version__":
            continue
        obj = getattr(polypat, name)
        assert f"polypat.{name}" in ids, f"polypat.{name} has no entry in the API reference"
        doc = obj.__doc__
        if (
            name == "hookimpl"
        ):  # a pluggy marker instance: its docstring is the attribute's in hookspecs
            doc = "Decorator for a plugin's hook implementations"
        first = _words(doc.strip().splitlines()[0])[:6]
        assert " ".join(first) in joined, (
            f"the docstring of polypat.{name} is not in the API reference"
        )


def test_every_page_in_docs_is_built(site):
    pages = sorted(
        p.relative_to(ROOT / "docs").with_suffix("") for p in (ROOT / "docs").rglob("*.md")
    )
    for page in pages:
        built = (
            site / page / "index.html"
            if page.name != "index"
            else site / page.parent / "index.html"
        )
        assert built.is_file(), f"docs/{page}.md was not built"


def test_readme_is_short_and_its_links_exist():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(readme.encode("utf-8")) <= 10 * 1024
    assert "<!-- ci:install -->" in readme and "<!-- ci:test -->" in readme
    links = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", readme)
    local = [link for link in links if not re.match(r"[a-z]+://", link)]
    assert local, "the README links into the docs"
    missing = [link for link in local if not (ROOT / link).exists()]
    assert not missing, missing


def test_readme_python_examples_run(tmp_path):
    """The README's Python tour runs as written (in a scratch folder: it writes its outputs) and its
    optimization converges."""
    from test_lint import readme_python_blocks

    code = "\n".join(readme_python_blocks((ROOT / "README.md").read_text(encoding="utf-8")))
    code += "\nassert result.converged, result\n"
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=600
    )
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    assert (tmp_path / "planar.usda").is_file() and (tmp_path / "planar.png").is_file()


def test_readme_names_only_commands_that_exist():
    """Every ``polypat COMMAND`` in the README's shell blocks and prose is a command of the CLI."""
    from polypat.cli import COMMANDS

    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    shell = "\n".join(re.findall(r"^```bash\n(.*?)^```", readme, flags=re.M | re.S))
    named = set(re.findall(r"(?:^|&& |\.venv/bin/)polypat ([a-z][a-z-]*)", shell, flags=re.M))
    named |= set(re.findall(r"`polypat ([a-z][a-z-]*)", readme))
    assert named, "the README's tour names commands"
    unknown = sorted(named - set(COMMANDS))
    assert not unknown, f"the README names commands polypat does not have: {unknown}"
