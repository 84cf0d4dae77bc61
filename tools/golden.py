"""Golden outputs: write every file of a fixed set of commands, then compare two such sets byte for byte.

A refactoring must not change a result. This script runs, through the installed `mpc-depth` command
(so it does not depend on where anything lives inside the package):

- `run` of the three paper configs and of every example config;
- the shipped sweep (configs/sweeps/alpha_beta.yaml);
- `frontier configs/paper/step.yaml --seeds 1 --points 3`;
- `reproduce --seeds 2`;
- `stability`.

Usage:

    python tools/golden.py write DIR          # run the commands, one sub-folder each, in DIR
    python tools/golden.py compare OLD NEW    # exit 1 if any file differs (or is missing on one side)

The comparison masks only what names the version, the place or the time of a run: the provenance
fields of the JSON files ("versions", "platform", "command"), the wall-clock solve times that run.json
keeps (solve_time_*), the checkout's own path (each set records it in root.txt, so two checkouts in
different folders compare), and the PNG files' text chunks (matplotlib writes its version there).
Everything else, every CSV, JSON value, Markdown table and pixel, must be the same bytes.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
import sys
import zlib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PROVENANCE_KEYS = ("versions", "platform", "command")


def commands() -> dict[str, list[str]]:
    runs = {
        f"run-{p.parent.name}-{p.stem}": ["run", str(p)]
        for p in sorted((ROOT / "configs" / "paper").glob("*.yaml"))
        + sorted((ROOT / "configs" / "examples").glob("*.yaml"))
    }
    return {
        **runs,
        "sweep-alpha_beta": ["sweep", str(ROOT / "configs" / "sweeps" / "alpha_beta.yaml"), "--workers", "2"],
        "frontier-step": ["frontier", str(ROOT / "configs" / "paper" / "step.yaml"), "--seeds", "1", "--points", "3"],
        "reproduce": ["reproduce", "--seeds", "2"],
        "stability": ["stability"],
    }


def write(out: Path) -> int:
    exe = shutil.which("mpc-depth") or str(Path(sys.executable).parent / "mpc-depth")
    out.mkdir(parents=True, exist_ok=True)
    (out / "root.txt").write_text(f"{ROOT}\n")
    failed = 0
    for name, args in commands().items():
        target = out / name
        proc = subprocess.run([exe, *args, "--out", str(target), "--force"], capture_output=True, text=True)
        print(f"{name:32s} exit {proc.returncode}")
        (out / f"{name}.exit").write_text(f"{proc.returncode}\n")
        if proc.returncode not in (0, 1):  # 1: a documented result (a diverged variant), still golden
            failed += 1
            print(proc.stderr[-2000:], file=sys.stderr)
    return 1 if failed else 0


def _masked_json(data):
    if isinstance(data, dict):
        return {
            k: ("<masked>" if k in PROVENANCE_KEYS or k.startswith("solve_time_") else _masked_json(v))
            for k, v in data.items()
        }
    if isinstance(data, list):
        return [_masked_json(v) for v in data]
    return data


def _png_pixels(raw: bytes) -> bytes:
    """The PNG's chunks without its text chunks (tEXt, iTXt, zTXt: software, version)."""
    chunks, pos = [], 8
    while pos < len(raw):
        length = int.from_bytes(raw[pos : pos + 4], "big")
        kind = raw[pos + 4 : pos + 8]
        if kind not in (b"tEXt", b"iTXt", b"zTXt"):
            chunks.append(raw[pos : pos + 12 + length])
        pos += 12 + length
    return b"".join(chunks)


def normalised(path: Path, root: str = "") -> bytes:
    raw = path.read_bytes()
    if root and path.suffix != ".png":
        raw = raw.replace(root.encode(), b"<root>")
    if path.suffix == ".json":
        return json.dumps(_masked_json(json.loads(raw)), indent=1).encode()
    if path.suffix == ".png":
        return _png_pixels(raw)
    return raw


def files(folder: Path) -> dict[str, Path]:
    return {
        str(p.relative_to(folder)): p
        for p in sorted(folder.rglob("*"))
        if p.is_file() and not p.name.startswith(".mpc-depth.lock") and p.name != "root.txt"
    }


def _root(folder: Path) -> str:
    path = folder / "root.txt"
    return path.read_text().strip() if path.is_file() else ""


def compare(old: Path, new: Path) -> int:
    a, b = files(old), files(new)
    root_a, root_b = _root(old), _root(new)
    bad = 0
    for rel in sorted(set(a) | set(b)):
        if rel not in a or rel not in b:
            print(f"only in {'new' if rel in b else 'old'}: {rel}")
            bad += 1
            continue
        if normalised(a[rel], root_a) != normalised(b[rel], root_b):
            print(f"differs: {rel}")
            bad += 1
    digest = hashlib.sha256(b"".join(zlib.compress(normalised(a[r], root_a)) for r in sorted(a))).hexdigest()[:16]
    print(f"{len(set(a) | set(b))} files compared, {bad} differ (old set {digest})")
    return 1 if bad else 0


def main(argv: list[str]) -> int:
    if len(argv) == 2 and argv[0] == "write":
        return write(Path(argv[1]))
    if len(argv) == 3 and argv[0] == "compare":
        return compare(Path(argv[1]), Path(argv[2]))
    print(__doc__.strip().split("\n\n")[2], file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
