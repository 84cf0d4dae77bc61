"""mkdocs hooks of the docs site (mkdocs.yml: hooks).

Docstrings show doctests (`>>> ` lines and the output after them) in free text as well as under
"Examples"; Markdown would read them as text, and their output as links (`['conventional', 'energy']`).
This hook fences every such run of lines as a `pycon` block, in the pages and in the docstrings that
mkdocstrings renders (it takes the site's Markdown extensions).
"""

from __future__ import annotations

import re

from markdown import Extension
from markdown.preprocessors import Preprocessor
from mkdocs.plugins import event_priority

FENCE = re.compile(r"^\s*(```|~~~)")


class DoctestFence(Preprocessor):
    def run(self, lines: list[str]) -> list[str]:
        out: list[str] = []
        fenced = False
        i = 0
        while i < len(lines):
            line = lines[i]
            if FENCE.match(line):
                fenced = not fenced
            if fenced or not line.startswith(">>> "):
                out.append(line)
                i += 1
                continue
            out.append("```pycon")
            while i < len(lines) and lines[i].strip():  # the prompts and their output, to a blank line
                out.append(lines[i])
                i += 1
            out.append("```")
        return out


class DoctestExtension(Extension):
    def extendMarkdown(self, md):
        md.preprocessors.register(DoctestFence(md), "doctest_fence", 30)  # before fenced_code (25)


@event_priority(100)  # before mkdocstrings takes the extensions
def on_config(config):
    config.markdown_extensions.append(DoctestExtension())
    return config
