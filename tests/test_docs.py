"""Every code block of README.md and the docs pages runs, in a fresh copy of the repository's files.

What a block is, by its fence's language:
- `sh`: each line is a shell command, run in order; `# exit N` at its end is the exit code it must
  give (0 otherwise).
- `console`: `$ COMMAND` lines, each followed by what it prints (stdout and stderr); a line `...`
  stands for any lines, and `...` inside a line for any text.
- `python`: a script, run with the project's Python in the copy's folder (the package it imports is
  the one under test, as for the commands).
- `yaml`: a scenario (checked with `mpc-depth validate`), or with `<!-- test: file PATH -->` before it,
  a file written there for the blocks after it.
- `text`: a listing or a tree, not run; `c`: C code the reader compiles (not run here: tests/test_export.py builds the exported C).

`<!-- test: slow -->` before a block runs it only with the slow tests (`make test-all`); `<!-- test:
venv -->` runs it (slow) in a fresh virtual environment, for the install lines. The default test runs
the other blocks of a document in order; the slow one runs them all. Commands run with COLUMNS=100 so
that tables wrap the same way everywhere.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
from conftest import ROOT

DOCS = [
    "README.md",
    "docs/tutorial.md",
    "docs/commands.md",
    "docs/scenarios.md",
    "docs/vehicles.md",
    "docs/findings.md",
    "docs/speed.md",
    "docs/python.md",
    "docs/development.md",
    "docs/export.md",
]
LANGUAGES = {"sh", "console", "python", "yaml", "text", "c"}
BIN = Path(sys.executable).parent


@dataclass
class Block:
    doc: str
    line: int
    lang: str
    text: str
    marks: tuple[str, ...]
    file: str | None = None

    @property
    def slow(self) -> bool:
        return "slow" in self.marks or "venv" in self.marks

    def __str__(self) -> str:
        return f"{self.doc}:{self.line} ({self.lang})"


def blocks(doc: str) -> list[Block]:
    lines = (ROOT / doc).read_text(encoding="utf-8").splitlines()
    out: list[Block] = []
    i = 0
    while i < len(lines):
        m = re.match(r"^```(\S*)\s*$", lines[i])
        if not m:
            i += 1
            continue
        start = i
        j = i + 1
        while not lines[j].startswith("```"):
            j += 1
        marks, file = [], None
        k = start - 1
        while k >= 0 and lines[k].startswith("<!-- test:"):
            word = lines[k][len("<!-- test:") :].removesuffix("-->").strip()
            if word.startswith("file "):
                file = word[5:].strip()
            else:
                marks.extend(w.strip() for w in word.split(","))
            k -= 1
        out.append(Block(doc, start + 1, m.group(1), "\n".join(lines[start + 1 : j]), tuple(marks), file))
        i = j + 1
    return out


LEFT_OUT = {".venv", "runs", "build", "dist", "__pycache__", ".pytest_cache", ".hypothesis", ".git"}


def tracked_files() -> list[str]:
    """The files a fresh clone has: git's tracked and new files (not ignored), or outside a git
    checkout (a copy of one) every file but the set-up and the outputs."""
    res = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT, capture_output=True, text=True)
    if res.returncode == 0 and res.stdout.strip():
        return res.stdout.splitlines()
    out = []
    for p in sorted(ROOT.rglob("*")):
        parts = p.relative_to(ROOT).parts
        if set(parts) & LEFT_OUT or any(part.endswith(".egg-info") for part in parts):
            continue
        if any((ROOT.joinpath(*parts[:i])).is_symlink() for i in range(1, len(parts))):
            continue  # inside a linked folder (mpc_depth/configs): the link is copied as a link
        if p.is_file() or p.is_symlink():
            out.append(str(p.relative_to(ROOT)))
    return out


def fresh_copy(dest: Path) -> Path:
    """The repository's files as a fresh clone has them."""
    names = tracked_files()
    for name in names:
        src = ROOT / name
        if src.is_symlink():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            os.symlink(os.readlink(src), dest / name)
        elif src.is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / name)
    return dest


def environment(bin_dir: Path, fresh: bool = False) -> dict[str, str]:
    """The blocks' environment: `bin_dir` first on PATH. PYTHONPATH stays (it names the tree under test
    when that is not the installed one, as in a second git worktree), except in a fresh virtual
    environment (`fresh`), whose own installation is what its blocks test."""
    drop = ("VIRTUAL_ENV", "PYTHONPATH") if fresh else ("VIRTUAL_ENV",)
    env = {k: v for k, v in os.environ.items() if k not in drop}
    env.update(PATH=f"{bin_dir}{os.pathsep}{env.get('PATH', '')}", COLUMNS="100", TERM="dumb")
    return env


def shell(command: str, cwd: Path, env: dict, timeout: float = 1800) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", "-c", command], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


def expected_exit(line: str) -> tuple[str, int]:
    m = re.search(r"#\s*exit (\d+)\b", line)
    return line, int(m.group(1)) if m else 0


def output_pattern(expected: list[str]) -> re.Pattern:
    parts = []
    for line in expected:
        if line.strip() == "...":
            parts.append(r"(?:[^\n]*\n)*?")
        else:
            parts.append(".*?".join(re.escape(p) for p in line.rstrip().split("...")) + r"[ \t]*\n")
    return re.compile("".join(parts))


def run_block(block: Block, cwd: Path, env: dict) -> None:
    if block.lang in ("text", "c"):  # a listing, or C the reader compiles (tests/test_export.py builds it)
        return
    if block.lang == "sh":
        for raw in block.text.splitlines():
            line = raw.strip()
            if not line or line.startswith("#"):
                continue
            command, code = expected_exit(line)
            res = shell(command, cwd, env)
            assert res.returncode == code, (
                f"{block}: `{command}` exited {res.returncode}, not {code}:\n{res.stdout}\n{res.stderr}"
            )
        return
    if block.lang == "console":
        chunks: list[tuple[str, list[str]]] = []
        for line in block.text.splitlines():
            if line.startswith("$ "):
                chunks.append((line[2:], []))
            else:
                assert chunks, f"{block}: output before any `$ ` command"
                chunks[-1][1].append(line)
        for command, expected in chunks:
            command, code = expected_exit(command)
            res = shell(command, cwd, env)
            assert res.returncode == code, f"{block}: `{command}` exited {res.returncode}, not {code}:\n{res.stderr}"
            printed = "\n".join(line.rstrip() for line in (res.stdout + res.stderr).splitlines()) + "\n"
            assert output_pattern(expected).search(printed), (
                f"{block}: `{command}` printed\n{printed}\nnot\n" + "\n".join(expected)
            )
        return
    if block.lang == "python":
        # beside the copy, not in it: the script's folder comes first on sys.path, so from there it
        # imports the package under test, as the `mpc-depth` commands do, and every block shares its
        # compiled batch kernel (numba's cache is kept beside the module it compiles: a copy of the
        # package in the copy would compile it afresh, about 20 s, in each document)
        script = cwd.parent / f"block-{Path(block.doc).stem}-{block.line}.py"
        script.write_text(block.text + "\n", encoding="utf-8")
        res = subprocess.run(
            [sys.executable, str(script)], cwd=cwd, env=env, capture_output=True, text=True, timeout=1800
        )
        assert res.returncode == 0, f"{block} failed:\n{res.stdout}\n{res.stderr}"
        return
    if block.lang == "yaml":
        path = cwd / (block.file or f".block-{Path(block.doc).stem}-{block.line}.yaml")
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(block.text + "\n", encoding="utf-8")
        if block.file is None:
            res = shell(f"mpc-depth validate {path}", cwd, env)
            assert res.returncode == 0, f"{block} is not a valid scenario:\n{res.stderr}"
        return
    raise AssertionError(f"{block}: unknown block language {block.lang!r}; use one of {sorted(LANGUAGES)}")


def run_doc(doc: str, tmp_path: Path, slow: bool) -> int:
    work = fresh_copy(tmp_path / "clone")
    env = environment(BIN)
    ran = 0
    for block in blocks(doc):
        if block.slow and not slow:
            continue
        if "venv" in block.marks:
            venv = tmp_path / "venv"
            if not venv.exists():
                subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=600)
            run_block(block, work, environment(venv / "bin", fresh=True))
        else:
            run_block(block, work, env)
        ran += 1
    return ran


@pytest.mark.parametrize("doc", DOCS)
def test_every_block_has_a_known_language(doc):
    found = blocks(doc)
    assert found, doc
    for block in found:
        assert block.lang in LANGUAGES, f"{block}: give the fence a language: {sorted(LANGUAGES)}"


# the pages whose quick blocks take longest (25–42 s each on 2 busy cores: many short runs, tables over
# seeds): their blocks run in the slow suite only (test_code_blocks_run_all runs every block of
# every page), so that `make test` stays as quick as it was before these pages existed
LONG_DOCS = {"docs/findings.md", "docs/scenarios.md", "docs/commands.md", "docs/vehicles.md"}


@pytest.mark.parametrize("doc", [d for d in DOCS if d not in LONG_DOCS])
def test_code_blocks_run(doc, tmp_path):
    assert run_doc(doc, tmp_path, slow=False) > 0


@pytest.mark.slow
@pytest.mark.parametrize("doc", DOCS)
def test_code_blocks_run_all(doc, tmp_path):
    assert run_doc(doc, tmp_path, slow=True) > 0


def test_output_pattern():
    pattern = output_pattern(["a", "...", "c ... e"])
    assert pattern.search("a\nb\nb\nc d e\n") and not pattern.search("a\nc\n")
