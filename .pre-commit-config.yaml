# The checks of `make lint`, run on each commit: `.venv/bin/pip install pre-commit`, then
# `.venv/bin/pre-commit install`. Local hooks run the tools of the project's own environment (the
# versions pinned in pyproject.toml's dev extra), so they need no download and agree with CI.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check
        entry: .venv/bin/ruff check --force-exclude
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format --check
        entry: .venv/bin/ruff format --check --force-exclude
        language: system
        types: [python]
      - id: mypy
        name: mypy (the package)
        entry: .venv/bin/mypy
        language: system
        pass_filenames: false
        types: [python]
      - id: import-linter
        name: the layers' import contract
        entry: .venv/bin/lint-imports
        language: system
        pass_filenames: false
        types: [python]
