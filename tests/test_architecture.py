"""The package's architecture: no import cycle, no private name across modules, small modules, kept layers.

References, each independent of ``tools/arch_check.py`` (which CI runs too): the import graph that
grimp (import-linter's library) builds, for the cycles; each import statement's own text as grimp
reports it, for private names; Python's tokenizer rather than its parser, for reads of another
object's private attribute; plain line counts; and import-linter's layers contract in
pyproject.toml (``lint-imports``). The feature × engine table of docs/architecture.md must be what
stst.capabilities generates from the engines' own checks.
"""

from __future__ import annotations

import io
import re
import shutil
import subprocess
import sys
import tokenize
from pathlib import Path

import grimp
import pytest

from stst.capabilities import feature_markdown

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "stst"
MAX_LINES = 800
MAX_FRIEND_READS = 5  # the limit of the issue that set these rules; each must say why (# friend:)
PROTOCOL_NAMES = {"_asdict", "_replace", "_fields", "_make", "_field_defaults", "_value_"}


@pytest.fixture(scope="module")
def graph():
    return grimp.build_graph("stst", exclude_type_checking_imports=True)


def test_no_import_cycle(graph):
    # depth-first search for a back edge over grimp's graph of direct imports (lazy ones included)
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    cycle: list[str] = []

    def visit(module: str, path: list[str]) -> bool:
        state[module] = 1
        for imported in sorted(graph.find_modules_directly_imported_by(module)):
            if not imported.startswith("stst"):
                continue
            if state.get(imported) == 1:
                cycle.extend(path[path.index(imported) :] + [imported])
                return True
            if imported not in state and visit(imported, [*path, imported]):
                return True
        state[module] = 2
        return False

    sys.setrecursionlimit(10_000)
    for module in sorted(graph.modules):
        if module not in state and visit(module, [module]):
            break
    assert not cycle, " -> ".join(cycle)


def test_no_private_name_is_imported_from_another_module(graph):
    found = []
    for importer in sorted(graph.modules):
        for imported in graph.find_modules_directly_imported_by(importer):
            for detail in graph.get_import_details(importer=importer, imported=imported):
                names = re.search(r"\bimport\s+\(?(.*)", detail["line_contents"])
                if names and re.search(r"(^|[\s,(])_[A-Za-z0-9]\w*", names.group(1)):
                    found.append(f"{importer}:{detail['line_number']}: {detail['line_contents']}")
    assert not found, "\n".join(found)


def _private_reads(path: Path) -> tuple[list[str], list[str]]:
    """``x._name`` with x not self/cls/super()/type(...): (plain reads, reads on a ``# friend:`` line)."""
    text = path.read_text(encoding="utf-8")
    lines = text.splitlines()
    tokens = [t for t in tokenize.generate_tokens(io.StringIO(text).readline) if t.type != tokenize.NL]
    plain, friends = [], []
    for k in range(2, len(tokens)):
        name, dot, before = tokens[k], tokens[k - 1], tokens[k - 2]
        if name.type != tokenize.NAME or dot.string != "." or not name.string.startswith("_"):
            continue
        if name.string.startswith("__") and name.string.endswith("__") or name.string in PROTOCOL_NAMES:
            continue
        if before.string in ("self", "cls") and (k < 3 or tokens[k - 3].string != "."):
            continue
        if before.string == ")" and _called(tokens, k - 2) in ("super", "type"):
            continue
        if before.type == tokenize.NUMBER:  # 1._5 is no attribute
            continue
        if (
            lines[name.start[0] - 1].lstrip().startswith(("from ", "import "))
        ):  # a module's path, a package's own
            continue
        where = f"{path.relative_to(ROOT)}:{name.start[0]}: {lines[name.start[0] - 1].strip()}"
        (friends if "# friend:" in lines[name.start[0] - 1] else plain).append(where)
    return plain, friends


def _called(tokens, close: int) -> str:
    """The name called by the call whose closing parenthesis is ``tokens[close]``."""
    depth = 0
    for k in range(close, -1, -1):
        depth += {")": 1, "(": -1}.get(tokens[k].string, 0)
        if depth == 0:
            return tokens[k - 1].string if k else ""
    return ""


def test_at_most_five_reads_of_another_objects_private_attribute_each_saying_why():
    plain, friends = [], []
    for path in sorted(PACKAGE.rglob("*.py")):
        p, f = _private_reads(path)
        plain += p
        friends += f
    assert not plain, "\n".join(plain)
    assert len(friends) <= MAX_FRIEND_READS, "\n".join(friends)


def test_no_module_over_800_lines():
    long = {
        str(p.relative_to(ROOT)): n
        for p in PACKAGE.rglob("*.py")
        if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_LINES
    }
    assert not long, long


def test_arch_check_agrees():
    done = subprocess.run(
        [sys.executable, str(ROOT / "tools" / "arch_check.py")], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert done.stdout.strip().endswith("architecture: ok")


@pytest.mark.skipif(shutil.which("lint-imports") is None, reason="import-linter is not installed")
def test_the_layers_contract_is_kept():
    done = subprocess.run(["lint-imports"], capture_output=True, text=True, cwd=ROOT)
    assert done.returncode == 0, done.stdout[-3000:]
    assert "0 broken" in done.stdout


def test_the_feature_engine_table_is_generated_from_the_code():
    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    begin = "<!-- BEGIN generated: stst.capabilities.feature_markdown() -->\n"
    block = text[text.index(begin) + len(begin) : text.index("<!-- END generated -->")]
    regenerate = "python -c 'from stst.capabilities import feature_markdown; print(feature_markdown())'"
    assert block == feature_markdown(), (
        f"docs/architecture.md is out of date: paste the output of {regenerate}"
    )
