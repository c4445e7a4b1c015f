"""docs/troubleshooting.md lists each warning polypat prints: every warning message in the code
(logged, appended to a result's warnings or printed as ``polypat: warning:``) has a row whose text
holds the message's first words."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _is_warning_call(node: ast.Call) -> bool:
    f = node.func
    if isinstance(f, ast.Attribute) and f.attr in ("warning", "warn"):
        return True
    if isinstance(f, ast.Attribute) and f.attr == "append" and "warn" in ast.unparse(f.value):
        return True
    return (
        isinstance(f, ast.Name)
        and f.id == "print"
        and bool(node.args)
        and "polypat: warning:" in ast.unparse(node.args[0])
    )


def _pieces(node: ast.AST) -> list[str]:
    """The constant text of a message expression, split at its placeholders."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return re.split(r"%[-#0-9.]*[sdfgr%]|\{[^}]*\}", node.value)
    if isinstance(node, ast.JoinedStr):
        out = [""]
        for v in node.values:
            if isinstance(v, ast.Constant):
                out[-1] += v.value
            else:
                out.append("")
        return out
    if isinstance(node, ast.BinOp):  # "a" + "b", "..." % args
        return _pieces(node.left) + (_pieces(node.right) if isinstance(node.op, ast.Add) else [])
    return []


def _lead(message: ast.AST) -> str | None:
    """The first constant run of at least three words, its first four words."""
    for piece in _pieces(message):
        piece = piece.replace("polypat: warning:", "")
        words = re.findall(r"[A-Za-z][\w'-]*", piece)
        if len(words) >= 3:
            return " ".join(words[:4])
    return None


def warning_messages() -> dict[str, str]:
    """``file:line`` -> the lead words of each warning message in polypat/ and plugins/."""
    found = {}
    for folder in ("polypat", "plugins"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            if "example_plugin" in path.parts:
                continue
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if isinstance(node, ast.Call) and node.args and _is_warning_call(node):
                    lead = _lead(node.args[0])
                    if lead:
                        found[f"{path.relative_to(ROOT)}:{node.lineno}"] = lead
    return found


def test_the_scan_finds_warnings():
    found = warning_messages()
    assert len(found) >= 20, found
    assert "left its coincident vertices" in found.values()  # io: a logged warning
    assert "hand applies to chiral" in found.values()  # cli: a printed one


def test_every_warning_is_in_troubleshooting():
    page = (ROOT / "docs" / "troubleshooting.md").read_text(encoding="utf-8")
    text = " ".join(re.findall(r"[A-Za-z][\w'-]*", page))
    missing = {where: lead for where, lead in warning_messages().items() if lead not in text}
    assert not missing, f"warnings not listed in docs/troubleshooting.md: {missing}"
