"""No module over 600 lines, no function over 80, no two modules of one name (issue 23).

Over the packages' source (``src/<pkg>/<pkg>/``). Functions compiled by numba (decorated with
``njit``/``jit``) are exempt: a kernel is one compiled loop, and its module's docstring says why
it is not split. A module name may stand in several packages only where it is one idea
(``SAME_IDEA``).
"""

from __future__ import annotations

import ast
from pathlib import Path
import sys

ROOT = Path(__file__).resolve().parents[1]
MAX_MODULE, MAX_FUNCTION = 600, 80

#: Module names in several packages that are one idea: each package's own exception types.
SAME_IDEA = {'errors.py'}


def sources(root: Path = ROOT) -> list[Path]:
    """Every module of every package's source tree."""
    if not (root / 'src').is_dir():
        return []
    return sorted(p for d in (root / 'src').iterdir() if (d / d.name).is_dir() for p in (d / d.name).rglob('*.py'))


def compiled(fn: ast.FunctionDef | ast.AsyncFunctionDef) -> bool:
    """Whether numba compiles the function (a kernel)."""
    for d in fn.decorator_list:
        d = d.func if isinstance(d, ast.Call) else d
        name = d.attr if isinstance(d, ast.Attribute) else getattr(d, 'id', '')
        if name in ('njit', 'jit', 'vectorize', 'guvectorize'):
            return True
    return False


def functions(tree: ast.AST, prefix: str = ''):
    """(qualified name, node) of every function, methods as ``Class.method``."""
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            yield prefix + node.name, node
            yield from functions(node, prefix + node.name + '.')
        elif isinstance(node, ast.ClassDef):
            yield from functions(node, prefix + node.name + '.')
        else:
            yield from functions(node, prefix)


def offenders(root: Path = ROOT) -> dict[str, str]:
    """Every long module, long function and module name used twice: key -> what it is."""
    out: dict[str, str] = {}
    seen: dict[str, list[str]] = {}
    for path in sources(root):
        rel = path.relative_to(root).as_posix()
        text = path.read_text(encoding='utf-8')
        count = len(text.splitlines())
        if count > MAX_MODULE:
            out[rel] = f'{count} lines'
        for name, fn in functions(ast.parse(text)):
            length = (fn.end_lineno or fn.lineno) - fn.lineno + 1
            if length > MAX_FUNCTION and not compiled(fn):
                out[f'{rel}::{name}'] = f'line {fn.lineno}, {length} lines'
        if path.name != '__init__.py' and path.name not in SAME_IDEA and 'commands' not in path.parts:
            seen.setdefault(path.name, []).append(rel)
    out.update({name: ', '.join(paths) for name, paths in seen.items() if len(paths) > 1})
    return out


def test_no_module_function_or_name_over_the_limits():
    found = offenders()
    assert not found, '\n'.join(f'{k}: {v}' for k, v in sorted(found.items()))


if __name__ == '__main__':          # report mode: python tests/test_sizes.py [ROOT]
    for key, what in sorted(offenders(Path(sys.argv[1]).resolve() if len(sys.argv) > 1 else ROOT).items()):
        print(f'{key}: {what}')
