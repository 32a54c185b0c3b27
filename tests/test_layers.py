"""The floors of bayeswl point down only: no module imports (at the top or inside a function)
anything of a higher layer, and no two modules import each other, however indirectly."""

import ast
from pathlib import Path

from .conftest import REPO

#: layer of each top-level module or package of bayeswl (a higher number sits above): a
#: module may import its own layer and those below it
LAYERS = {
    # the ground floor: errors, files, units, numbers, the package's version and data
    **dict.fromkeys(
        [
            "bayeswl",
            "errors",
            "fileio",
            "units",
            "_numba",
            "shipped",
            "signed_pickle",
            "catalogue",
            "estimators",
            "cosmology",
        ],
        0,
    ),  # fmt: skip
    "profiles": 1,
    **dict.fromkeys(
        [
            "lensing",
            "noise",
            "epsilon_density",
            "epsilon_selection",
            "redshifts",
            "priors",
            "regions",
            "shape_kernels",
        ],
        2,
    ),
    "config": 3,
    **dict.fromkeys(["model", "sampling"], 4),
    **dict.fromkeys(["likelihood", "likelihood_inputs", "simulate", "polish", "results"], 5),
    **dict.fromkeys(["skyproj", "shear_profile"], 6),
    "fit": 7,
    **dict.fromkeys(["analysis", "batch"], 8),
    **dict.fromkeys(["summary", "report", "realdata"], 9),
    **dict.fromkeys(["demo", "bench", "cli"], 10),
}


def _modules() -> dict[str, Path]:
    out = {}
    for f in (REPO / "bayeswl").rglob("*.py"):
        parts = list(f.relative_to(REPO).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = f
    return out


def _imports(mod: str, path: Path, known: set[str]) -> set[str]:
    """bayeswl modules that ``mod`` imports anywhere in its file (lazy imports included)."""
    pkg = mod if path.name == "__init__.py" else mod.rsplit(".", 1)[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")[: len(pkg.split(".")) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            names = [f"{target}.{a.name}" for a in node.names]
            # `from . import x` names a module x; `from .m import f` names module m
            out.update(n for n in names if n in known)
            if target in known:
                out.add(target)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name in known)
    out.discard(mod)
    return out


#: modules of a package that sit lower than their package: the survey reader and writer, which
#: the batch layer uses to fit simulated catalogues as read from their survey files
SUBMODULE_LAYERS = {"realdata.sky": 6, "realdata.survey_format": 6}


def _layer(mod: str) -> int:
    parts = mod.split(".")
    if ".".join(parts[1:3]) in SUBMODULE_LAYERS:
        return SUBMODULE_LAYERS[".".join(parts[1:3])]
    return LAYERS[parts[1] if len(parts) > 1 else "bayeswl"]


def test_every_module_has_a_layer():
    missing = {m.split(".")[1] for m in _modules() if "." in m} - set(LAYERS)
    assert not missing, f"give these a layer in LAYERS: {sorted(missing)}"


def test_no_module_imports_a_higher_layer():
    mods = _modules()
    known = set(mods)
    upward = []
    for mod, path in mods.items():
        for dep in _imports(mod, path, known):
            if dep != "bayeswl" and _layer(dep) > _layer(mod):
                upward.append(f"{mod} (layer {_layer(mod)}) imports {dep} (layer {_layer(dep)})")
    assert not upward, "\n".join(sorted(upward))


def test_no_import_cycles():
    mods = _modules()
    known = set(mods)
    graph = {m: _imports(m, p, known) - {"bayeswl"} for m, p in mods.items()}
    for pkg in [m for m in known if (REPO / "bayeswl").exists()]:
        graph[pkg] = {
            d for d in graph[pkg] if not d.startswith(pkg + ".")
        }  # a package's re-exports
    seen: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> None:
        seen[m] = 1
        stack.append(m)
        for d in sorted(graph.get(m, ())):
            if seen.get(d) == 1:
                raise AssertionError("import cycle: " + " -> ".join(stack[stack.index(d) :] + [d]))
            if d not in seen:
                visit(d)
        stack.pop()
        seen[m] = 2

    for m in sorted(graph):
        if m not in seen:
            visit(m)
