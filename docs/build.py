"""`make docs`, step one: the generated pages of the docs site, before `mkdocs build --strict` renders it.

- docs/outputs.md from the column reference (mpc_depth/output/columns.py); it is checked in, and
  tests/test_outputs.py fails when it is stale;
- docs/reference/: one page per public module of mpc_depth (rendered by mkdocstrings from the
  docstrings), and docs/reference/index.md, which links every module and every public class and
  function in it, layer by layer. These are not checked in (.gitignore): `make docs` writes them.

The modules are found by griffe (which mkdocstrings uses to read them), without importing them.

python docs/build.py
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
REFERENCE = DOCS / "reference"

# the package's layers, top to bottom (pyproject.toml's import contract), and what each holds
LAYERS = [
    ("mpc_depth", "the package: the API's names in one import"),
    ("mpc_depth.cli", "the command line: one thin module per command group, over mpc_depth.api"),
    ("mpc_depth.api", "the public functions: a scenario in, the command's files as data out"),
    ("mpc_depth.plots", "figures (matplotlib, imported when first drawn)"),
    ("mpc_depth.studies", "what a command computes, as data"),
    ("mpc_depth.export", "the controller as C for the vehicle, and its check in the loop"),
    ("mpc_depth.output", "files: CSV, JSON, run folders, the column reference"),
    ("mpc_depth.analysis", "pure functions: metrics, stability, Pareto fronts"),
    ("mpc_depth.loop", "the closed loop: one run, or many through the compiled kernel"),
    ("mpc_depth.control", "the controller: prediction, the QP, the electrical cost, the solvers"),
    ("mpc_depth.vehicle", "the vehicle and its world: design model, plant, disturbances, reference, energy"),
    ("mpc_depth.config", "scenario and sweep files: schema, safe YAML, overrides, presets"),
    ("mpc_depth.kernel", "the closed loop's pieces, compiled by numba"),
    ("mpc_depth.errors", "every error class, with its exit code"),
    ("mpc_depth.moved", "the module paths of 0.1, for one release"),
]
SKIPPED = {"configs", "data", "__main__"}  # shipped files, not code; the `python -m mpc_depth` entry


def public_modules():
    """Every module of mpc_depth (griffe objects), depth first, without the shipped data."""
    import griffe

    package = griffe.load("mpc_depth", search_paths=[str(ROOT)], docstring_parser="numpy")

    def walk(module):
        yield module
        for member in module.members.values():
            if not member.is_alias and member.is_module and member.name not in SKIPPED:
                yield from walk(member)

    return list(walk(package))


def members(module) -> tuple[list[str], list[str]]:
    """The module's public classes and functions, by path: its own, and those its `__all__` names
    from elsewhere (the package's `run`, `sweep`, ...), by the path where they are defined."""
    own = [m for m in module.members.values() if not m.is_alias and m.is_public]
    classes = [m.path for m in own if m.is_class]
    functions = [m.path for m in own if m.is_function]
    exported = module.exports or ()
    for name in exported:
        member = module.members.get(name) if isinstance(name, str) else None
        if member is None or not member.is_alias:
            continue
        try:
            target = member.final_target
        except Exception:  # an alias to outside the package: not in this reference
            continue
        if not target.path.startswith("mpc_depth") or target.is_module:
            continue
        (classes if target.is_class else functions).append(target.path)
    return classes, functions


def summary(module) -> str:
    text = module.docstring.value.strip() if module.docstring else ""
    first = text.split("\n\n")[0].replace("\n", " ")
    return first.replace("|", "\\|")


def page(module) -> str:
    return f"# `{module.path}`\n\n[API reference](index.md) · layer `{layer_of(module.path)}`\n\n::: {module.path}\n"


def layer_of(path: str) -> str:
    for name, _ in LAYERS:
        if path == name or path.startswith(name + "."):
            if name != "mpc_depth":
                return name
    return "mpc_depth"


def index(modules) -> str:
    by_layer: dict[str, list] = {name: [] for name, _ in LAYERS}
    for module in modules:
        by_layer[layer_of(module.path)].append(module)
    lines = [
        "# API reference",
        "",
        f"Every public module of mpc_depth ({len(modules)} of them), layer by layer from the top (each",
        "layer imports only those below it), with its public classes and functions. A module's page holds",
        "its docstrings: every signature, parameter and return value, with the annotated types linked. Start with",
        "[`mpc_depth`](mpc_depth.md) and [`mpc_depth.api`](mpc_depth.api.md), the functions the commands",
        "call; the [Python API](../python.md) page shows them at work. This page and the module pages are",
        "written by `make docs` (docs/build.py) from the source.",
        "",
    ]
    for name, what in LAYERS:
        group = by_layer[name]
        if not group:
            continue
        lines += [f"## `{name}`: {what}", "", "| module | classes | functions |", "|---|---|---|"]
        for module in group:
            classes, functions = members(module)
            link = f"[`{module.path}`]({module.path}.md)"
            about = summary(module)
            cls = ", ".join(f"[`{p.rsplit('.', 1)[1]}`][{p}]" for p in dict.fromkeys(classes))
            fns = ", ".join(f"[`{p.rsplit('.', 1)[1]}`][{p}]" for p in dict.fromkeys(functions))
            lines.append(f"| {link}<br>{about} | {cls} | {fns} |")
        lines.append("")
    return "\n".join(lines)


def build() -> list[Path]:
    sys.path.insert(0, str(ROOT))
    from mpc_depth.output.columns import outputs_markdown

    written = [DOCS / "outputs.md"]
    written[0].write_text(outputs_markdown(), encoding="utf-8")
    modules = public_modules()
    shutil.rmtree(REFERENCE, ignore_errors=True)
    REFERENCE.mkdir()
    for module in modules:
        (REFERENCE / f"{module.path}.md").write_text(page(module), encoding="utf-8")
    (REFERENCE / "index.md").write_text(index(modules) + "\n", encoding="utf-8")
    written.append(REFERENCE / "index.md")
    return written


if __name__ == "__main__":
    written = build()
    count = len(list(REFERENCE.glob("*.md"))) - 1
    print(
        f"wrote {written[0].relative_to(ROOT)} and {REFERENCE.relative_to(ROOT)}/ (index.md and {count} module pages)"
    )
