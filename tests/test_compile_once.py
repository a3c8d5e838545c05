"""Compiled code passes no Python integer or boolean constant to another kernel.

numba types such a constant as a literal (``Literal[int](3)``, ``Literal[bool](False)``) and
compiles the callee, and every kernel the literal reaches below it, once more for each
constant, beside the ``int64`` or ``bool`` version that a Python caller or a variable gets.
The copies do the same arithmetic and only cost compile time: ``mpc._plane_solve_into`` (the
MPC's QP) was compiled four times, the navigation filter's update six, about 10 s of a fresh
clone's test warm-up and as much again in the tests. Constants that kernels pass are NumPy
scalars (``np.int64(50)``, ``np.bool_(True)``), which numba types as ``int64`` and ``bool``.

The rule is checked on the source (the ``ast`` of every module of the package): a call from
an ``@njit`` function to an ``@njit`` function of the package may not have an ``int`` or
``bool`` constant, or a module-level name bound to one, as an argument. A loaded kernel cannot
be checked instead: numba registers a callee's signatures only when it compiles the caller, not
when it loads the caller from its cache.
"""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
from numba import njit

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "auvpf"


def _module_name(path: Path, package: Path) -> str:
    parts = path.relative_to(package.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_compiled(fn: ast.FunctionDef) -> bool:
    for decorator in fn.decorator_list:
        target = decorator.func if isinstance(decorator, ast.Call) else decorator
        if ast.unparse(target).split(".")[-1] in ("njit", "jit"):
            return True
    return False


def _plain_constant(node: ast.AST):
    """The int or bool a node is written as (``3``, ``-1``, ``True``), else None."""
    sign = 1
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        node, sign = node.operand, -1
    if isinstance(node, ast.Constant) and type(node.value) is bool:
        return node.value
    if isinstance(node, ast.Constant) and type(node.value) is int:
        return sign * node.value
    return None


def _module_constants(tree: ast.Module) -> dict[str, object]:
    out = {}
    for statement in tree.body:
        if not isinstance(statement, ast.Assign):
            continue
        for target in statement.targets:
            pairs = (zip(target.elts, statement.value.elts, strict=False)
                     if isinstance(target, ast.Tuple) and isinstance(statement.value, ast.Tuple)
                     else [(target, statement.value)])
            for name, value in pairs:
                if isinstance(name, ast.Name) and _plain_constant(value) is not None:
                    out[name.id] = _plain_constant(value)
    return out


def _imported_from(module: str, node: ast.ImportFrom, is_package: bool) -> str:
    if not node.level:
        return node.module or ""
    base = module.split(".")
    base = base[:len(base) - node.level + (1 if is_package else 0)]
    return ".".join(base + ([node.module] if node.module else []))


def _constant_arguments(package: Path = PACKAGE) -> list[str]:
    """Every argument of a compiled call between the package's kernels that is a constant."""
    trees = {_module_name(p, package): (p, ast.parse(p.read_text("utf-8"), str(p)))
             for p in sorted(package.rglob("*.py"))}
    kernels = {m: {f.name for f in tree.body if isinstance(f, ast.FunctionDef)
                   and _is_compiled(f)} for m, (_, tree) in trees.items()}
    constants = {m: _module_constants(tree) for m, (_, tree) in trees.items()}
    found = []
    for module, (path, tree) in trees.items():
        callees, names = set(kernels[module]), dict(constants[module])
        for statement in tree.body:
            if isinstance(statement, ast.ImportFrom):
                source = _imported_from(module, statement, path.name == "__init__.py")
                for alias in statement.names:
                    local = alias.asname or alias.name
                    if alias.name in kernels.get(source, ()):
                        callees.add(local)
                    if alias.name in constants.get(source, {}):
                        names[local] = constants[source][alias.name]
        for fn in tree.body:
            if not (isinstance(fn, ast.FunctionDef) and _is_compiled(fn)):
                continue
            for call in ast.walk(fn):
                if not (isinstance(call, ast.Call) and isinstance(call.func, ast.Name)
                        and call.func.id in callees):
                    continue
                for k, arg in enumerate([*call.args, *(kw.value for kw in call.keywords)]):
                    value = _plain_constant(arg)
                    if value is None and isinstance(arg, ast.Name) and arg.id in names:
                        value = f"{arg.id} = {names[arg.id]!r}"
                    if value is not None:
                        found.append(f"{path.relative_to(package.parent)}:{call.lineno}: "
                                     f"{fn.name} -> {call.func.id}, argument {k}: {value}")
    return found


def test_compiled_calls_pass_no_python_constants():
    found = _constant_arguments()
    assert not found, "pass a NumPy scalar instead (np.int64, np.bool_):\n" + "\n".join(found)


def test_the_check_finds_a_constant_argument(tmp_path):
    package = tmp_path / "pkg"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "a.py").write_text("from numba import njit\nLIMIT = 50\n\n\n@njit\n"
                                  "def f(x, n):\n    return x + n\n")
    (package / "b.py").write_text(
        "import numpy as np\nfrom numba import njit\n\nfrom .a import LIMIT, f\n\n\n@njit\n"
        "def g(x):\n    return f(x, 3) + f(x, LIMIT) + f(x, -1) + f(x, np.int64(3)) + f(x, x)\n")
    found = _constant_arguments(package)
    assert sorted(line.split(": ", 1)[1] for line in found) == [
        "g -> f, argument 1: -1", "g -> f, argument 1: 3", "g -> f, argument 1: LIMIT = 50"]


def test_numba_compiles_a_callee_again_for_a_literal_but_not_for_a_numpy_scalar():
    """The premise of the rule, on this numba: one signature per literal constant."""

    @njit
    def callee(x, n):
        return x + n

    @njit
    def with_literal(x):
        return callee(x, 3)

    @njit
    def with_numpy_scalar(x):
        return callee(x, np.int64(3))

    with_numpy_scalar(1.0)
    callee(1.0, 3)
    assert len(callee.signatures) == 1  # int64, from compiled code and from Python alike
    with_literal(1.0)
    assert len(callee.signatures) == 2
