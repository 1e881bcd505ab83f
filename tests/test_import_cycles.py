"""No package has an import circle among its own modules (issue 23).

A circle hides a module that owns nothing clearly: two modules that need each other are one idea
split in the wrong place, and which of them may be imported first depends on who came first.

The rule, per package (``src/<pkg>/<pkg>/``):

* every ``import`` and ``from ... import`` counts, relative ones resolved; ``from pkg import
  name`` points at the module ``pkg.name`` where there is one, else at ``pkg``;
* imports deferred into a function count as well: deferring one to save start-up time is fine,
  deferring one so that the circle it closes does not fail at import time is not. In effect, a
  deferred import is allowed unless it closes a circle;
* imports under ``if TYPE_CHECKING:`` do not count (they are annotations only and never run);
* a circle is a strongly connected group of more than one module.

``python tests/test_import_cycles.py [ROOT]`` prints every circle of a checkout with its edges.
"""

from __future__ import annotations

import ast
from pathlib import Path
import sys

import pytest

ROOT = Path(__file__).resolve().parents[1]


def packages(src: Path) -> list[str]:
    """The workspace's Python packages (``src/<pkg>/<pkg>/__init__.py``)."""
    return sorted(d.name for d in src.iterdir() if (d / d.name / '__init__.py').is_file())


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    """The ids of the nodes inside ``if TYPE_CHECKING:`` (or ``typing.TYPE_CHECKING``) blocks."""
    skip = set()
    for n in ast.walk(tree):
        if isinstance(n, ast.If):
            test = n.test
            if (isinstance(test, ast.Name) and test.id == 'TYPE_CHECKING') or \
                    (isinstance(test, ast.Attribute) and test.attr == 'TYPE_CHECKING'):
                skip |= {id(x) for b in n.body for x in ast.walk(b)}
    return skip


def graph(package: str, src: Path) -> dict[str, dict[str, int]]:
    """Module -> {imported module of the same package: the line of the first such import}."""
    root = src / package / package
    modules = {'.'.join(p.relative_to(root.parent).with_suffix('').parts).removesuffix('.__init__'): p
               for p in sorted(root.rglob('*.py')) if '__pycache__' not in p.parts}

    def owner(name: str) -> str | None:
        while name and name not in modules:
            name = name.rpartition('.')[0]
        return name or None

    edges: dict[str, dict[str, int]] = {m: {} for m in modules}
    for name, path in modules.items():
        tree = ast.parse(path.read_text(encoding='utf-8'))
        skip = _type_checking_nodes(tree)
        here = name.split('.') if path.name == '__init__.py' else name.split('.')[:-1]
        for n in ast.walk(tree):
            if id(n) in skip:
                continue
            if isinstance(n, ast.Import):
                targets = [owner(a.name) for a in n.names]
            elif isinstance(n, ast.ImportFrom):
                if n.level:
                    parts = here[:len(here) - (n.level - 1)]
                    head = '.'.join(parts + ([n.module] if n.module else []))
                else:
                    head = n.module or ''
                targets = [f'{head}.{a.name}' if f'{head}.{a.name}' in modules else owner(head) for a in n.names]
            else:
                continue
            for target in targets:
                if target and target != name:
                    edges[name][target] = min(n.lineno, edges[name].get(target, n.lineno))
    return edges


def circles(edges: dict[str, dict[str, int]]) -> list[list[str]]:
    """The strongly connected groups of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(edges[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                out.append(sorted(group))

    sys.setrecursionlimit(max(10_000, sys.getrecursionlimit()))
    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def describe(package: str, src: Path) -> list[str]:
    """One line per circle: its modules and the imports (file:line) that join them."""
    edges = graph(package, src)
    lines = []
    for group in circles(edges):
        members = set(group)
        joins = [f'{a} -> {b} ({a.replace(".", "/")}.py:{line})' for a in group
                 for b, line in sorted(edges[a].items()) if b in members]
        lines.append(f'{package}: {", ".join(group)}\n    ' + '\n    '.join(joins))
    return lines


def test_the_rule_sees_a_deferred_circle_and_skips_type_checking(tmp_path):
    pkg = tmp_path / 'pkg' / 'pkg'
    pkg.mkdir(parents=True)
    (pkg / '__init__.py').write_text('')
    (pkg / 'a.py').write_text('from .b import x\n')
    (pkg / 'b.py').write_text('x = 1\n\ndef f():\n    from . import a\n')
    (pkg / 'c.py').write_text('from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .d import y\n')
    (pkg / 'd.py').write_text('from pkg.c import z\n')
    edges = graph('pkg', tmp_path)
    assert edges['pkg.a'] == {'pkg.b': 1} and edges['pkg.b'] == {'pkg.a': 4}
    assert edges['pkg.c'] == {} and edges['pkg.d'] == {'pkg.c': 1}
    assert circles(edges) == [['pkg.a', 'pkg.b']]


@pytest.mark.parametrize('package', packages(ROOT / 'src'))
def test_no_import_circle(package):
    found = describe(package, ROOT / 'src')
    assert not found, 'import circles:\n' + '\n'.join(found)


if __name__ == '__main__':          # report mode
    src = (Path(sys.argv[1]).resolve() if len(sys.argv) > 1 else ROOT) / 'src'
    found = [line for p in packages(src) for line in describe(p, src)]
    print('\n'.join(found) if found else 'no import circles')
