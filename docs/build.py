"""`make docs`: docs/outputs.md from the column reference, and the API reference (HTML, pdoc) in docs/api/.

python docs/build.py [--api-dir DIR]
"""

from __future__ import annotations

import argparse
import pkgutil
from pathlib import Path

DOCS = Path(__file__).resolve().parent


def modules() -> list[str]:
    """mpc_depth and its public modules (pdoc adds those the package's __all__ names, and the
    modules of subpackages, by itself; the shipped configs and data are not code)."""
    import mpc_depth

    names = ["mpc_depth"]
    for info in pkgutil.iter_modules(mpc_depth.__path__):
        if info.name in ("configs", "data") or info.name.startswith("_") or info.name in mpc_depth.__all__:
            continue
        names.append(f"mpc_depth.{info.name}")
    return names


def build(api_dir: Path) -> Path:
    import pdoc
    import pdoc.render

    from mpc_depth.output.columns import outputs_markdown

    (DOCS / "outputs.md").write_text(outputs_markdown(), encoding="utf-8")
    pdoc.render.configure(docformat="numpy", footer_text="mpc-depth")
    pdoc.pdoc(*modules(), output_directory=Path(api_dir))
    return Path(api_dir) / "index.html"


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--api-dir", type=Path, default=DOCS / "api")
    index = build(parser.parse_args().api_dir)
    print(f"wrote {DOCS / 'outputs.md'} and {index.parent}/ (open {index})")
