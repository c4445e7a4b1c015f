"""The project's static checks, run by CI through the test suite: ruff (configured in
pyproject.toml) over the tree, and mypy over polypat's public names and the README's examples."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import polypat

ROOT = Path(__file__).resolve().parents[1]


def test_ruff_check_passes():
    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "ruff",
            "check",
            "--no-cache",
            "--output-format",
            "concise",
            str(ROOT),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
    )
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr[-2000:]


def test_ruff_format_is_kept():
    """The tree is formatted with ``ruff format`` (line length 100, pyproject.toml)."""
    out = subprocess.run(
        [sys.executable, "-m", "ruff", "format", "--check", "--no-cache", str(ROOT)],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
    )
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr[-2000:]


def readme_python_blocks(text: str) -> list[str]:
    """The bodies of the README's ```python fenced blocks, in order."""
    return re.findall(r"^```python\n(.*?)^```", text, flags=re.M | re.S)


def test_readme_python_blocks_are_found():
    blocks = readme_python_blocks(
        "x\n```python\na = 1\n```\n```bash\nls\n```\n```python\nb = 2\n```\n"
    )
    assert blocks == ["a = 1\n", "b = 2\n"]
    assert readme_python_blocks((ROOT / "README.md").read_text(encoding="utf-8"))


def test_mypy_on_public_api_and_readme_examples(tmp_path):
    """Every name of ``polypat.__all__`` as a type checker sees it, and the README's Python
    examples (all blocks, in order, as one script) type-check against them."""
    names = ", ".join(n for n in polypat.__all__ if n != "__version__")
    uses = "\n".join(f"print(polypat.{n})" for n in polypat.__all__)
    readme = "\n".join(readme_python_blocks((ROOT / "README.md").read_text(encoding="utf-8")))
    script = tmp_path / "readme_examples.py"
    script.write_text(
        f"import polypat\nfrom polypat import {names}\n{uses}\n\n{readme}", encoding="utf-8"
    )
    cmd = [
        sys.executable,
        "-m",
        "mypy",
        "--follow-imports=silent",
        "--no-error-summary",
        "--cache-dir",
        str(tmp_path / "cache"),
        str(ROOT / "polypat" / "__init__.py"),
        str(script),
    ]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr[-2000:]
