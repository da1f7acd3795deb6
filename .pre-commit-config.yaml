# The checks .ci/run makes, before each commit: `pip install -e '.[dev]' && pre-commit install`.
# Local hooks run the tools installed in the active venv (the versions pinned by the dev extra),
# so pre-commit, CI and an editor all use the same ruff and mypy; nothing is downloaded.
# All hooks: `pre-commit run --all-files`.
repos:
  - repo: local
    hooks:
      - id: ruff-check
        name: ruff check (lint)
        entry: ruff check --force-exclude
        language: system
        types_or: [python, pyi]
      - id: ruff-format
        name: ruff format (rewrites files; the commit then fails until they are added)
        entry: ruff format --force-exclude
        language: system
        types_or: [python, pyi]
      - id: mypy
        name: mypy (the lineart package, settings in pyproject.toml)
        entry: mypy lineart
        language: system
        types: [python]
        files: ^lineart/
        pass_filenames: false  # the whole package: errors depend on more than the changed files
      - id: lint-imports
        name: import-linter (the layers of pyproject.toml)
        entry: lint-imports
        language: system
        types: [python]
        files: ^lineart/
        pass_filenames: false
