"""The engine's extension points and packaging (issue 11): registries that drive the engine,
the typed case in SI, one producer per column, no import circle, shipped data."""
import ast
import functools
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import edt_exudyn as edt
from edt_exudyn.engine import forces
from edt_exudyn.engine.attitude import ATTITUDES, compiled_derivatives
from edt_exudyn.engine.case import SCHEMA, si_name
from edt_exudyn.physics.kernels import layout as L

PACKAGE = Path(edt.__file__).parent


def test_typed_case_is_si_and_frozen():
    # Reference: the case file's raw values and the unit of each suffix
    case = edt.load_case("PER1")
    assert case.orbit.inclination_rad == pytest.approx(math.radians(case["orbit.inclination_deg"]), rel=1e-15)
    assert case.simulation.duration_s == pytest.approx(case["simulation.duration_days"] * 86400.0, rel=1e-15)
    assert case.simulation.stop_altitude_m == pytest.approx(case["simulation.stop_altitude_km"] * 1e3, rel=1e-15)
    assert case.orbit.semi_major_axis_m == pytest.approx(6378136.303 + case["orbit.altitude_km"] * 1e3, rel=1e-15)
    with pytest.raises(Exception):
        case.orbit.inclination_rad = 0.0
    # every schema key has exactly one attribute
    for section, keys in SCHEMA.items():
        for key in keys:
            assert hasattr(getattr(case, section), si_name(key)[0]), (section, key)


def test_force_registry_drives_the_compiled_sum():
    from edt_exudyn.physics.kernels.force_sum import TERM_KERNELS, force_context, total_accel
    from edt_exudyn.physics.kernels.forces import tether_direction

    assert TERM_KERNELS == tuple(t.kernel for t in forces.FORCES.values())
    case = edt.load_case("EM1-tape", {"perturbations.drag": True})
    blocks = forces.compose(case)
    y0 = ATTITUDES["alv"].initial_state(case)
    r, v = y0[:3], y0[3:]
    u = tether_direction(r, blocks[L.BLK_FORCE])
    ctx = force_context(0.0, r, u[0], u[1], u[2], blocks)
    # Reference: each registered kernel called on its own
    parts = {name: term.kernel(0.0, r, v, ctx, blocks) for name, term in forces.FORCES.items()}
    np.testing.assert_allclose(total_accel(0.0, r, v, ctx, blocks), sum(parts.values()), rtol=1e-15, atol=0)
    assert ctx[L.CTX_HEIGHT] == pytest.approx(np.linalg.norm(r) - 6378137.0, abs=30e3)
    # a switch in blocks[BLK_TERMS] removes exactly its term
    off = list(blocks)
    off[L.BLK_TERMS] = blocks[L.BLK_TERMS].copy()
    off[L.BLK_TERMS][list(forces.FORCES).index("lorentz")] = 0.0
    np.testing.assert_allclose(total_accel(0.0, r, v, ctx, tuple(off)), parts["gravity"] + parts["drag"],
                               rtol=1e-15, atol=0)
    assert np.linalg.norm(parts["lorentz"]) > 0.0 and np.linalg.norm(parts["drag"]) > 0.0


def test_attitude_registry_indexes_the_compiled_dispatch():
    from edt_exudyn.physics.kernels._generated_attitudes import DERIVATIVES, derivative

    assert DERIVATIVES == compiled_derivatives()
    case = edt.load_case("OPE1")
    blocks = forces.compose(case)
    y = ATTITUDES["alv"].initial_state(case)
    dy = np.empty(6)
    derivative(0.0, y, blocks, dy)
    # Reference: Kepler's point-mass acceleration, -mu r / |r|^3
    r = y[:3]
    np.testing.assert_allclose(dy[3:], -edt.constants.MU_EARTH_M3_S2 * r / np.linalg.norm(r) ** 3, rtol=1e-13)
    np.testing.assert_array_equal(dy[:3], y[3:])
    names = [n for n, m in ATTITUDES.items() if m.compiled]
    assert blocks[L.BLK_FORCE][L.FORCE_ATTITUDE] == names.index("alv")


def test_generated_dispatch_is_the_registries_text(monkeypatch):
    # Reference: the generator run on the registries now; the committed files must be its output
    from edt_exudyn.engine import dispatch
    from edt_exudyn.engine.context import build_context
    for path, source in dispatch.GENERATED.items():
        assert path.read_text() == source(), f"{path.name} is stale: run python -m edt_exudyn.engine.dispatch"
    # and a run refuses files that no longer match the registries (an entry added, not regenerated)
    dispatch.check_current()
    extra = dict(forces.FORCES, extra=forces.FORCES["drag"])
    monkeypatch.setattr(forces, "FORCES", extra)
    assert "extra" in dispatch.terms_source()
    with pytest.raises(RuntimeError, match="python -m edt_exudyn.engine.dispatch"):
        build_context(edt.load_case("OPE1"))


def test_recorder_refuses_a_column_with_two_producers():
    from edt_exudyn.engine.recorder import _merge
    cols = {"t_s": np.zeros(2)}
    with pytest.raises(RuntimeError, match="produced twice"):
        _merge(cols, {"t_s": np.ones(2)}, "test")


def _package_modules(package_root: Path) -> dict[str, Path]:
    """Dotted module name -> file, for every module and package of ``package_root``."""
    modules = {}
    for f in package_root.rglob("*.py"):
        rel = f.relative_to(package_root.parent).with_suffix("")
        name = ".".join(rel.parts[:-1] if rel.parts[-1] == "__init__" else rel.parts)
        modules[name] = f
    return modules


def _module_imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """Package-internal modules imported anywhere in ``path``: at module level and inside
    functions, methods, conditionals and ``try`` blocks alike (one ``ast.walk`` over the
    whole tree), and ``importlib.import_module``: a constant name is that module, an f-string
    ``f"{__package__}.{name}"`` or ``f"pkg.sub.{name}"`` is every module of that package (what
    it may load), and any other argument fails the scan (an import it cannot read).

    ``import a.b.c`` and ``from a.b import c`` both name the module they load: ``a.b.c``
    when it is a module, else ``a.b`` (``c`` is then a name inside ``a.b``). Relative imports
    are resolved against the importing module's package (``from . import y`` in
    ``edt_exudyn.physics.kernels.x`` is ``edt_exudyn.physics.kernels.y``; ``from ..attitude import A`` is
    ``edt_exudyn.engine.attitude``). Parent packages that Python initialises on the way are not
    counted: a package's ``__init__`` is a dependency only when names are taken from it."""
    is_package = path.name == "__init__.py"
    package = name.split(".") if is_package else name.split(".")[:-1]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        dynamic = None
        if (isinstance(node, ast.Call) and node.args
                and getattr(node.func, "attr", getattr(node.func, "id", None)) in ("import_module", "__import__")):
            arg = node.args[0]
            if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                dynamic = [arg.value]
            else:
                prefix = _fstring_package(arg, ".".join(package))
                if prefix is None:
                    raise AssertionError(f"{path}:{node.lineno}: an import the scan cannot read")
                dynamic = [m for m in modules if m.startswith(prefix + ".")]
        if isinstance(node, ast.Import) or dynamic is not None:
            for dotted in dynamic if dynamic is not None else [a.name for a in node.names]:
                parts = dotted.split(".")
                # the longest prefix that is one of our modules ("import a.b.c" loads a.b.c)
                for k in range(len(parts), 0, -1):
                    if ".".join(parts[:k]) in modules:
                        out.add(".".join(parts[:k]))
                        break
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                if node.level - 1 > len(package) - 1:
                    raise AssertionError(f"{path}: relative import beyond the top-level package")
                base = package[: len(package) - (node.level - 1)]
                target = base + (node.module.split(".") if node.module else [])
            else:
                target = node.module.split(".")
            target = ".".join(target)
            if target not in modules:
                continue
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                out.add(sub if sub in modules else target)
    out.discard(name)
    return out


def _fstring_package(arg, package: str):
    """The package ``pkg`` of an f-string ``f"pkg.{...}"`` or ``f"{__package__}.{...}"``, else None."""
    if not isinstance(arg, ast.JoinedStr) or len(arg.values) < 2:
        return None
    first, second = arg.values[0], arg.values[1]
    if isinstance(first, ast.Constant) and first.value.endswith("."):
        return first.value[:-1]
    if (isinstance(first, ast.FormattedValue) and isinstance(first.value, ast.Name)
            and first.value.id == "__package__" and isinstance(second, ast.Constant)
            and second.value.startswith(".")):
        return ".".join([package] + [p for p in second.value.split(".") if p])
    return None


def _import_graph(package_root: Path) -> dict[str, set[str]]:
    modules = _package_modules(package_root)
    return {m: _module_imports(m, f, modules) for m, f in modules.items()}


@functools.lru_cache(maxsize=None)
def _package_graph() -> dict[str, set[str]]:
    """The package's import graph, read once for the circle and the layer checks."""
    return _import_graph(PACKAGE)


def _circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted:
    every import circle lies inside one of them."""
    index, low, on_stack, stack, out = {}, {}, set(), [], []

    def visit(m):
        index[m] = low[m] = len(index)
        stack.append(m)
        on_stack.add(m)
        for d in sorted(graph[m]):
            if d not in index:
                visit(d)
                low[m] = min(low[m], low[d])
            elif d in on_stack:
                low[m] = min(low[m], index[d])
        if low[m] == index[m]:
            component = []
            while True:
                d = stack.pop()
                on_stack.discard(d)
                component.append(d)
                if d == m:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for m in sorted(graph):
        if m not in index:
            visit(m)
    return sorted(out)


def _one_circle(graph: dict[str, set[str]], component: list[str]) -> list[str]:
    """A shortest import circle through the first module of ``component`` (for the message)."""
    inside, start = set(component), component[0]
    paths, seen = [[start]], {start}
    while paths:
        path = paths.pop(0)
        for d in sorted(graph[path[-1]] & inside):
            if d == start:
                return path + [start]
            if d not in seen:
                seen.add(d)
                paths.append(path + [d])
    raise AssertionError("not a strongly connected component")


# Circles known and owned elsewhere. Nothing else may be listed here.
KNOWN_CIRCLES = []


def test_import_scan_reads_every_import(tmp_path):
    # Reference: a hand-written package whose every import form names a known module
    root = tmp_path / "pkg"
    (root / "sub").mkdir(parents=True)
    (root / "__init__.py").write_text("from .a import f\n")
    (root / "a.py").write_text("def f():\n    from . import b\n    from .sub import c\n")
    (root / "b.py").write_text("import pkg.sub.d as D\nclass K:\n    def m(self):\n        from .sub.c import g\n")
    (root / "sub" / "__init__.py").write_text("X = 1\n")
    (root / "sub" / "c.py").write_text("def g():\n    from ..a import f\n    from . import X\n")
    (root / "sub" / "d.py").write_text("try:\n    from pkg import b\nexcept ImportError:\n    pass\n"
                                       "import importlib\nimportlib.import_module('pkg.sub')\n")
    (root / "e.py").write_text("import importlib\ndef load(n):\n    return importlib.import_module(f'pkg.sub.{n}')\n")
    (root / "sub" / "f.py").write_text("import importlib\nfor n in ('c', 'd'):\n"
                                       "    importlib.import_module(f'{__package__}.{n}')\n")
    graph = _import_graph(root)
    assert graph == {
        "pkg": {"pkg.a"},
        "pkg.a": {"pkg.b", "pkg.sub.c"},
        "pkg.b": {"pkg.sub.d", "pkg.sub.c"},
        "pkg.sub": set(),
        "pkg.sub.c": {"pkg.a", "pkg.sub"},
        "pkg.sub.d": {"pkg.b", "pkg.sub"},
        "pkg.e": {"pkg.sub.c", "pkg.sub.d", "pkg.sub.f"},
        "pkg.sub.f": {"pkg.sub.c", "pkg.sub.d"},
    }
    assert _circles(graph) == [["pkg.a", "pkg.b", "pkg.sub.c", "pkg.sub.d"]]
    # an import whose name the scan cannot read fails it
    (root / "g.py").write_text("import importlib\ndef load(n):\n    return importlib.import_module(n)\n")
    with pytest.raises(AssertionError, match="cannot read"):
        _import_graph(root)


def test_no_import_circle_between_modules():
    # Reference: the strongly connected components of the graph of every import, module
    # level and inside functions alike
    graph = _package_graph()
    found = _circles(graph)
    unknown = [c for c in found if c not in KNOWN_CIRCLES]
    assert not unknown, "import circles:\n" + "\n".join(" -> ".join(_one_circle(graph, c)) + f"  (all of {c})"
                                                       for c in unknown)


# The layers, bottom up (issue 21 item 4): data flows one way, so a module imports only modules of
# its own layer or of the layers below it. The foundations (errors, constants, interrupt, the
# data files) sit at the package top below every layer; the physics models in physics/ (the
# numba kernels and the exudyn tether model included); the engine in engine/ (the case, the
# registries, the run driver and context, the recorder, the outputs and the run's figures); the
# applications in apps/ beside the public API (the package's __init__ and __main__), which
# they may use.
LAYERS = ("foundation", "physics", "engine", "apps")
FOUNDATIONS = ("errors", "constants", "interrupt", "keys", "data")


def _layer(module: str) -> int:
    """The rank of ``module``'s layer in LAYERS (the public API ranks with the applications)."""
    parts = module.split(".")
    if len(parts) == 1 or parts[1:] == ["__main__"]:
        return LAYERS.index("apps")
    if len(parts) == 2 and parts[1] in FOUNDATIONS:
        return 0
    if parts[1] in LAYERS[1:]:
        return LAYERS.index(parts[1])
    raise AssertionError(f"{module} is in no layer: put it in {', '.join(LAYERS[1:])}/ or among the foundations")


def _upward_imports(graph: dict[str, set[str]]) -> list[str]:
    """``importer -> imported`` for every import of a higher layer than the importer's (every
    module must be in a layer)."""
    for m in graph:
        _layer(m)
    return [f"{m} ({LAYERS[_layer(m)]}) -> {d} ({LAYERS[_layer(d)]})"
            for m in sorted(graph) for d in sorted(graph[m]) if _layer(d) > _layer(m)]


def test_layer_scan_finds_an_upward_import_anywhere(tmp_path):
    # Reference: a hand-written package with one import up a layer, hidden in a function
    root = tmp_path / "pkg"
    for layer in LAYERS[1:]:
        (root / layer).mkdir(parents=True)
        (root / layer / "__init__.py").write_text("")
    (root / "__init__.py").write_text("from .apps.cli import main\n")
    (root / "errors.py").write_text("")
    (root / "physics" / "model.py").write_text("from ..errors import *\ndef f():\n    from ..engine import run\n")
    (root / "engine" / "run.py").write_text("from pkg.physics import model\nfrom .. import errors\n")
    (root / "apps" / "cli.py").write_text("import pkg.engine.run\nimport pkg\ndef main():\n    pass\n")
    graph = _import_graph(root)
    assert _upward_imports(graph) == ["pkg.physics.model (physics) -> pkg.engine.run (engine)"]
    (root / "flat.py").write_text("")
    with pytest.raises(AssertionError, match="pkg.flat is in no layer"):
        _upward_imports(_import_graph(root))


def test_layers_import_only_downwards():
    # Reference: the graph of every import (module level and inside functions) against the
    # layer of each module, read from its folder
    upward = _upward_imports(_package_graph())
    assert not upward, "imports up a layer (move the code to the layer it belongs to):\n" + "\n".join(upward)


# Functions fit in one reading (issue 21 item 5): at most this many lines, decorators aside,
# unless generated (a file that starts with "# Generated by") or a numeric kernel that says so
# in its docstring ("Numeric kernel: ...", with the reason it stays in one piece).
MAX_FUNCTION_LINES = 80


def _long_functions(package_root: Path) -> list[str]:
    """``file:line name (n lines)`` of every function over MAX_FUNCTION_LINES that is neither
    generated nor a documented numeric kernel."""
    out = []
    for f in sorted(package_root.rglob("*.py")):
        text = f.read_text()
        if text.startswith("# Generated by"):
            continue
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                lines = node.end_lineno - node.lineno + 1
                if lines > MAX_FUNCTION_LINES and "numeric kernel:" not in (ast.get_docstring(node) or "").lower():
                    out.append(f"{f.relative_to(package_root.parent)}:{node.lineno} {node.name} ({lines} lines)")
    return out


def test_function_length_scan_counts_every_function(tmp_path):
    # Reference: hand-written functions of known lengths, a method and a nested one among them
    import textwrap
    root = tmp_path / "pkg"
    root.mkdir()
    body = "".join(f"x{i} = {i}\n" for i in range(MAX_FUNCTION_LINES))   # with its def: one line too many
    (root / "a.py").write_text("def long():\n" + textwrap.indent(body, "    ") + "\n\ndef short():\n    pass\n\n\n"
                               "class K:\n    def method(self):\n        def inner():\n"
                               + textwrap.indent(body, "            ") + "        return inner\n")
    (root / "b.py").write_text('def kernel():\n    """Numeric kernel: one loop numba keeps in registers."""\n'
                               + textwrap.indent(body, "    "))
    (root / "c.py").write_text("# Generated by a generator\ndef generated():\n" + textwrap.indent(body, "    "))
    found = _long_functions(root)
    assert [line.split()[1] for line in found] == ["long", "method", "inner"], found
    assert found[0] == f"pkg/a.py:1 long ({MAX_FUNCTION_LINES + 1} lines)"


def test_functions_fit_in_one_reading():
    # Reference: the line span of every function of the package, read from its syntax tree
    long = _long_functions(PACKAGE)
    assert not long, (f"functions over {MAX_FUNCTION_LINES} lines (split them, or document a numeric kernel "
                      "with 'Numeric kernel: why' in its docstring):\n" + "\n".join(long))


def test_shipped_cases_come_from_the_package_not_the_working_directory(tmp_path):
    (tmp_path / "cases").mkdir()
    (tmp_path / "cases" / "OPE1.toml").write_text('description = "a local impostor"\n[orbit]\naltitude_km = 700.0\n')
    code = "import edt_exudyn as e; print(e.load_case('OPE1').orbit.semi_major_axis_m)"
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, check=True)
    assert float(out.stdout) == pytest.approx(6378136.303 + 600e3, rel=1e-12)


def test_shipped_dop853_tableau_is_the_published_one():
    # Reference: scipy's copy of the Dormand-Prince 8(5,3) coefficients
    from scipy.integrate._ivp import dop853_coefficients as d
    from edt_exudyn.physics.kernels.dop853_arc import dop853_tableau
    for ours, ref in zip(dop853_tableau(), (d.A, d.B, d.C, d.E3, d.E5, d.D)):
        np.testing.assert_array_equal(ours, ref)


def test_no_symlinks_and_one_version():
    root = PACKAGE.parent
    assert not any(p.is_symlink() for p in root.rglob("*") if ".venv" not in p.parts and ".git" not in p.parts)
    assert "version =" not in (root / "pyproject.toml").read_text().split("[tool.setuptools.dynamic]")[0]
    from importlib import metadata
    assert metadata.version("edt_exudyn") == edt.__version__


def test_every_package_folder_is_installed():
    # Reference: the folders of the source tree that hold an __init__.py; pyproject's explicit
    # package list must name each one, or `pip install .` ships a package without its layers
    import tomllib
    root = PACKAGE.parent
    listed = set(tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    folders = {".".join(f.parent.relative_to(root).parts) for f in PACKAGE.rglob("__init__.py")
               if "__pycache__" not in f.parts}
    assert folders <= listed, f"packages missing from pyproject.toml: {sorted(folders - listed)}"


def test_electric_mode_is_checked_against_the_hardware():
    # an active system needs a supply to drive the current against the EMF; station keeping thrusts
    with pytest.raises(edt.CaseError, match="electric.mode"):
        edt.load_case("EM1-tape", {"electric.mode": "active"})
    assert edt.load_case("EM4-round").electric.mode == "active"
    with pytest.raises(edt.CaseError, match="electric.mode"):
        edt.load_case("SK-600km", {"electric.mode": "passive"})
