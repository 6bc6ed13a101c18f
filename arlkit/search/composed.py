"""Compose the search kernel with its parts into one cached compiled function.

Numba cannot cache a function that receives other compiled functions as arguments (it
recompiles it in every process, several seconds). So for each combination of parts this
module generates a small module whose ``composed`` function is
:func:`arlkit.search.kernel.run_simulations` with the part arguments
(:data:`arlkit.search.kernel.PART_ARGS`) removed from its signature and bound as globals
instead. The module is built from the kernel's syntax tree (``ast``), not by editing its
text: the part parameters are dropped from the parsed signature and every other global
the function reads is imported from the kernel's module. Numba caches ``composed`` on disk.

The file's name hashes the source of the kernel and of every part's module (and the numba
version), so editing either compiles afresh instead of loading stale machine code. The
cached file's text is compared with the freshly generated one (a SHA-256 digest of it is
also written in its first line): a file that was edited, truncated or corrupted is
rewritten. The module is then executed from the generated text itself, never from Python's
bytecode cache (a ``.pyc`` is checked only against the file's fixed mtime and size, so a
planted one would run; any left by an older arlkit is deleted). A module that still fails
is regenerated once and otherwise replaced by an in-memory module, so no cached file can
break a run or run code arlkit did not generate.

A part function that is not importable as ``module.name`` (defined in a closure or in
``__main__``) still works: the same generated source is executed in memory with the parts
as globals, without the on-disk cache.

Processes that start on a cold cache at once would each compile the same kernel:
:func:`compile_lock` makes the first call of a cached kernel take a lock named after it, so
one process compiles it and the others load its machine code from numba's cache.
"""

from __future__ import annotations

import ast
import builtins
import contextlib
import hashlib
import importlib
import inspect
import os
import sys
import types
import warnings
from collections import OrderedDict
from pathlib import Path

import numba

from arlkit._numba_cache import cache_root, first_compile_lock
from arlkit.search import kernel as _kernel
from arlkit.search.slots import KERNEL_SLOTS, PartKernels

__all__ = ["composed_kernel", "cache_dir", "composed_source", "compile_lock"]

_loaded: dict[tuple, object] = {}
#: The generated module's name of each kernel loaded from a cached file, by ``id`` of the
#: kernel (the kernels stay loaded for the process's life, in :data:`_loaded`): its compile
#: lock's name.
_module_names: dict[int, str] = {}
#: Kernels compiled in memory (a part that is not importable, e.g. defined in a notebook), by
#: the part functions themselves: building a second agent with the same parts reuses the
#: machine code instead of compiling again (several seconds). The oldest are dropped past
#: :data:`_IN_MEMORY_KEPT`, so a session that redefines its parts often does not hold them all.
_loaded_in_memory: "OrderedDict[tuple, object]" = OrderedDict()
_IN_MEMORY_KEPT = 32


def cache_dir() -> Path:
    return cache_root() / "kernels"


def _importable(fn) -> tuple[str, str] | None:
    py = getattr(fn, "py_func", fn)
    mod, name = getattr(py, "__module__", None), getattr(py, "__qualname__", "")
    if not mod or mod == "__main__" or "." in name or "<" in name:
        return None
    try:
        if getattr(importlib.import_module(mod), name, None) is not fn:
            return None
    except Exception:
        return None
    return mod, name


def _source_hash(modules) -> str:
    h = hashlib.sha256(numba.__version__.encode())
    # the kernel reads the parts interface (BeliefView, ROLLOUT, ...) and the tree's layout
    # and the belief model whose step it inlines (arlkit.search.belief_model)
    for m in sorted(set(modules) | {_kernel.__name__, "arlkit.search.parts", "arlkit.search.parts.interface",
                                    "arlkit.search.tree", "arlkit.search.belief_model", "arlkit.search.rng"}):
        try:
            h.update(inspect.getsource(sys.modules[m]).encode())
        except (OSError, TypeError, KeyError):
            h.update(m.encode())
    return h.hexdigest()[:16]


#: The part kernels that can opt in to the belief (:data:`arlkit.search.slots.KERNEL_SLOTS`), and
#: the kernel's compile-time switch of each.
BELIEF_SWITCHES = {s.name: f"_{s.name.upper()}_BELIEF" for s in KERNEL_SLOTS if s.belief_args}


def composed_source(imports: dict[str, tuple[str, str]] | None, debug: bool = False,
                    categorical: bool = False, wants_belief: frozenset = frozenset()) -> str:
    """The generated module: ``run_simulations`` renamed ``composed``, its part parameters
    removed (bound as globals: imported as ``from module import name as slot`` when
    ``imports`` maps each slot to ``(module, name)``, else injected when the source is
    executed), ``_DEBUG`` set to ``debug``, ``_CATEGORICAL`` to ``categorical`` (the reward
    belief's kind), the switch of each kernel slot in ``wants_belief``
    (:data:`BELIEF_SWITCHES`) to true, and every other global it reads imported from :mod:`arlkit.search.kernel`."""
    module = ast.parse(inspect.getsource(_kernel))
    (fn,) = [n for n in module.body if isinstance(n, ast.FunctionDef) and n.name == "run_simulations"]
    names = [a.arg for a in fn.args.args]
    parts = list(_kernel.PART_ARGS)
    if names[-len(parts):] != parts:
        raise RuntimeError(f"arlkit.search.kernel.run_simulations must end its signature with {parts}, got {names}")
    fn.args.args = fn.args.args[:-len(parts)]
    fn.name = "composed"
    fn.decorator_list = []
    assigned = {n.id for n in ast.walk(fn) if isinstance(n, ast.Name) and not isinstance(n.ctx, ast.Load)}
    read = {n.id for n in ast.walk(fn) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Load)}
    free = sorted(read - assigned - set(names) - set(dir(builtins)) - {"_DEBUG", "_CATEGORICAL"}
                  - set(BELIEF_SWITCHES.values()))
    fn.decorator_list = [ast.Name(id="_composed_jit", ctx=ast.Load())]
    missing = [n for n in free if not hasattr(_kernel, n)]
    if missing:
        raise RuntimeError(f"run_simulations reads globals that arlkit.search.kernel does not define: {missing}")
    lines = ['"""Generated by arlkit.search.composed from arlkit/search/kernel.py: do not edit."""',
             "import numba as _numba"]
    for name in free:
        value = getattr(_kernel, name)
        if isinstance(value, types.ModuleType):
            lines.append(f"import {value.__name__} as {name}")
        else:
            lines.append(f"from arlkit.search.kernel import {name}")
    if imports is not None:
        for slot in parts:
            mod, name = imports[slot]
            lines.append(f"from {mod} import {name} as _part_{slot}")
    # Each part is inlined into the loop (numba IR inlining, whatever decorator its author
    # used): a call that passes the tree's dozen arrays costs more than most parts' work.
    lines.append('_inline = _numba.njit(nogil=True, _nrt=False, inline="always", error_model="numpy")')
    for slot in parts:
        lines.append(f"{slot} = _inline(getattr(_part_{slot}, 'py_func', _part_{slot}))")
    lines.append(f"_DEBUG = {bool(debug)}")
    lines.append(f"_CATEGORICAL = {bool(categorical)}")
    unknown = set(wants_belief) - set(BELIEF_SWITCHES)
    if unknown:
        raise ValueError(f"wants_belief: {sorted(unknown)} cannot read the belief; only {sorted(BELIEF_SWITCHES)}")
    for slot, switch in BELIEF_SWITCHES.items():
        lines.append(f"{switch} = {slot in wants_belief}")
    # The kernel's own decorator (kernel_jit), plus numba's index checks in debug mode. With
    # numpy's error model a float division by zero gives inf instead of raising, so no
    # division in the loop pays for a zero check (the rules never divide by zero: an edge is
    # tried before UCB divides by its visits).
    lines.append(f"_composed_jit = _numba.njit(cache={imports is not None}, nogil=True, _nrt=False, "
                 f"boundscheck={bool(debug)}, error_model='numpy')")
    body = ast.Module(body=[fn], type_ignores=[])
    return "\n".join(lines) + "\n\n\n" + ast.unparse(body) + "\n"


def _disabled_jit() -> bool:
    return os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0")


def composed_kernel(kernels: PartKernels, debug: bool = False, categorical: bool = False):
    """A callable with the signature of ``run_simulations`` minus the part kernels, which
    ``kernels`` gives (each name in :data:`arlkit.search.kernel.PART_ARGS`, and in
    ``kernels.wants_belief`` the kernels that are passed the :class:`BeliefView`);
    ``categorical`` compiles the categorical reward draws in."""
    fns = {slot: getattr(kernels, slot) for slot in _kernel.PART_ARGS}
    wants_belief = frozenset(kernels.wants_belief)
    names = {slot: _importable(f) for slot, f in fns.items()}
    if _disabled_jit() or any(n is None for n in names.values()):
        return _in_memory(fns, debug, categorical, wants_belief)
    # The Beta-Bernoulli key is the one it always was, so its cached files stay valid; so is
    # the key of a planner none of whose parts reads the belief.
    key = (tuple(names.values()), bool(debug)) + ((True,) if categorical else ())
    if wants_belief:
        key += (("belief",) + tuple(sorted(wants_belief)),)
    if key in _loaded:
        return _loaded[key]
    source = composed_source(names, debug, categorical, wants_belief)
    digest = _source_hash([m for m, _ in names.values()])
    combo = hashlib.sha256(repr(key).encode()).hexdigest()[:12]
    modname = f"arlkit_kernel_{combo}_{digest}"
    text = f"# sha256 {hashlib.sha256(source.encode()).hexdigest()}\n" + source
    try:
        fn = _load(modname, cache_dir() / f"{modname}.py", text)
    except OSError:  # no writable cache folder: compile in memory instead
        return _in_memory(fns, debug, categorical, wants_belief)
    if fn is None:
        return _in_memory(fns, debug, categorical, wants_belief)
    _loaded[key] = fn
    _module_names[id(fn)] = modname
    return fn


def compile_lock(kernel):
    """The context to call ``kernel`` in: :func:`arlkit._numba_cache.first_compile_lock`
    named after its generated module, until this process has it compiled; nothing for a
    kernel compiled in memory (no other process can load it)."""
    name = _module_names.get(id(kernel))
    return contextlib.nullcontext() if name is None else first_compile_lock(name, kernel)


#: Every generated file gets this modification time. Its content is fixed by its name (the
#: name hashes everything the content is made from), so a file rewritten after damage is
#: the same file to numba's cache index and to Python's bytecode cache, which both key on
#: (mtime, size): the rewrite reloads the cached machine code instead of recompiling.
_FIXED_MTIME = 1_000_000_000


def _write(path: Path, text: str):
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    tmp.write_text(text)
    os.utime(tmp, (_FIXED_MTIME, _FIXED_MTIME))
    os.replace(tmp, path)


def _exec_verified(modname: str, path: Path, text: str) -> types.ModuleType:
    """The module ``modname`` made by executing ``text`` itself, compiled here, with ``path``
    as its file (numba keys its on-disk cache on that file). Python's bytecode cache is never
    read: a ``.pyc`` beside ``path`` carries only the file's mtime and size, which are fixed
    (:data:`_FIXED_MTIME`), so it could hold anyone's code."""
    module = types.ModuleType(modname)
    module.__file__ = str(path)
    sys.modules[modname] = module
    exec(compile(text, str(path), "exec", dont_inherit=True), module.__dict__)
    return module


def _remove_bytecode(path: Path, modname: str):
    """Delete the ``.pyc`` files an earlier arlkit (which imported the file) left for ``modname``."""
    for pyc in (path.parent / "__pycache__").glob(f"{modname}.*.pyc"):
        try:
            pyc.unlink()
        except OSError:
            pass


def _load(modname: str, path: Path, text: str):
    """The module generated as ``text``, after checking that the cached file at ``path``
    holds exactly ``text`` (rewritten when it does not); the code run is ``text`` itself,
    never bytecode from the cache. ``None`` if the module fails to execute twice (the file is
    rewritten in between), with one warning."""
    _remove_bytecode(path, modname)
    for attempt in range(2):
        try:
            current = path.read_text() if path.exists() else None
        except (OSError, UnicodeDecodeError):
            current = None
        if current != text:
            _write(path, text)
        try:
            return _exec_verified(modname, path, text).composed
        except Exception as err:  # numba refused the cache folder, or worse
            sys.modules.pop(modname, None)
            if attempt == 0:
                try:
                    path.unlink()
                except OSError:
                    pass
                continue
            warnings.warn(f"arlkit: the cached search kernel {path} failed to import ({type(err).__name__}: "
                          f"{err}); compiling it in memory instead", stacklevel=3)
    return None


def _in_memory(fns: dict, debug: bool, categorical: bool = False, wants_belief: frozenset = frozenset()):
    """The same generated module, executed in memory with the part kernels as globals (no
    on-disk cache: numba cannot cache a function without a source file), once per process
    for the same part functions and build (:data:`_loaded_in_memory`)."""
    key = (tuple(fns[slot] for slot in _kernel.PART_ARGS), bool(debug), bool(categorical), wants_belief,
           _disabled_jit())
    try:
        fn = _loaded_in_memory[key]
    except KeyError:
        pass
    except TypeError:  # a part that is not hashable: compile it each time
        return _compile_in_memory(fns, debug, categorical, wants_belief)
    else:
        _loaded_in_memory.move_to_end(key)
        return fn
    fn = _loaded_in_memory[key] = _compile_in_memory(fns, debug, categorical, wants_belief)
    while len(_loaded_in_memory) > _IN_MEMORY_KEPT:
        _loaded_in_memory.popitem(last=False)
    return fn


def _compile_in_memory(fns: dict, debug: bool, categorical: bool, wants_belief: frozenset):
    source = composed_source(None, debug, categorical, wants_belief)
    namespace = {"__name__": "arlkit_kernel_in_memory", **{f"_part_{slot}": fn for slot, fn in fns.items()}}
    exec(compile(source, "<arlkit composed kernel>", "exec"), namespace)
    return namespace["composed"]
