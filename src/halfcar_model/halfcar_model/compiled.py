"""Compiled kernels without numba's start-up: extensions built ahead of time by the set-up.

Importing numba and readying its compiler takes about a second, even when the kernel itself
comes from numba's on-disk cache, and every process that runs a kernel paid it: the vehicle
node before its first block, ``ridecomfort optimize`` before its first design. So
``make setup`` (``tools/build_kernels.py``) compiles the kernels of each kernel module ahead of
time with ``numba.pycc``, for this machine's CPU and with each kernel's own numba options, into
an extension module beside its source (``<module>_aot.<abi>.so``, not in git), which loads in
well under a millisecond and imports no numba.

A kernel module lists its kernels in ``KERNELS`` (name -> (a function returning the numba
dispatcher, the signature)). The extension carries a digest of the module's source (and of the
modules it imports from its own package: the constants its kernels read), the Python version and
this CPU's model and features; an extension whose digest differs (a kernel edited since the
set-up, a checkout moved to another machine) is not used, and the kernel comes from numba as
before (compiled on first use, ``cache=True``): the same code from the same source, only slower
to start.
"""

from __future__ import annotations

import ast
import functools
import hashlib
from importlib import import_module
from importlib.util import find_spec
from pathlib import Path
import platform
import sys

#: Suffix of an ahead-of-time extension's module name (``halfcar_model._kernels_aot``).
AOT_SUFFIX = '_aot'
#: Name of the function every extension exports: its digest (see :func:`digest`).
DIGEST_EXPORT = 'aot_digest'
#: Changes when the way extensions are built changes (old ones are then ignored).
FORMAT = 1


def cpu_identity() -> str | None:
    """Return the CPU's architecture, model and feature flags (the extensions are compiled for exactly these).

    None where unknown (no extension is used then).
    """
    try:
        text = Path('/proc/cpuinfo').read_text(errors='replace')
    except OSError:
        return None
    fields: dict[str, str] = {}
    for line in text.split('\n\n', 1)[0].splitlines():          # the first processor
        key, _, value = line.partition(':')
        fields.setdefault(key.strip(), value.strip())
    flags = fields.get('flags') or fields.get('Features')
    if not flags:
        return None
    return f'{platform.machine()}|{fields.get("model name", "")}|{" ".join(sorted(flags.split()))}'


def source_files(module: str) -> list[Path]:
    """Return the source files an ahead-of-time extension is built from.

    The kernel module's file and the files of the modules it imports from its own package
    (relative imports), found without importing any of them.
    """
    spec = find_spec(module)
    if spec is None or not spec.origin:
        raise ImportError(f'no module {module}')
    path = Path(spec.origin)
    package = module.rpartition('.')[0]
    files = [path]
    for node in ast.walk(ast.parse(path.read_bytes())):
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            names = [node.module] if node.module else [alias.name for alias in node.names]
            for name in names:
                sibling = find_spec(f'{package}.{name}')
                if sibling is not None and sibling.origin and Path(sibling.origin) not in files:
                    files.append(Path(sibling.origin))
    return files


def digest(module: str) -> int | None:
    """Return the digest an extension of ``module`` built now would carry (a positive int64).

    None where this CPU is unknown.
    """
    cpu = cpu_identity()
    if cpu is None:
        return None
    h = hashlib.sha256(f'{FORMAT}|{sys.version_info[:2]}|{cpu}'.encode())
    for path in source_files(module):
        h.update(path.name.encode() + b'\0' + path.read_bytes() + b'\0')
    return int.from_bytes(h.digest()[:7], 'little')


@functools.cache
def aot_module(module: str):
    """Return the current ahead-of-time extension of a kernel module, or None.

    The ahead-of-time extension of ``module`` if it was built from its current sources for
    this CPU, else None.
    """
    try:
        ext = import_module(module + AOT_SUFFIX)
        return ext if getattr(ext, DIGEST_EXPORT)() == digest(module) else None
    except (ImportError, OSError, AttributeError):
        return None


def kernel(module: str, name: str):
    """Return a kernel, ahead-of-time compiled where current, else numba's.

    Kernel ``name`` of ``module``: from its ahead-of-time extension when that is current,
    else numba's (``module.KERNELS[name]``, compiled or loaded from numba's cache).
    """
    ext = aot_module(module)
    if ext is not None:
        return getattr(ext, name)
    compile_kernel, _ = import_module(module).KERNELS[name]
    return compile_kernel()
