# Lint and type-check before each commit: `.venv/bin/pip install pre-commit && .venv/bin/pre-commit install`.
# The hooks are local: they run the ruff and mypy that `make test` installs into .venv (the
# versions of the test extras in pyproject.toml), so pre-commit downloads nothing.
# The same two commands are what tests/test_lint.py runs.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check (robconf, cli)
        entry: .venv/bin/ruff check
        language: system
        types: [python]
        files: ^(robconf|cli)/
      - id: mypy
        name: mypy (files from pyproject.toml)
        entry: .venv/bin/mypy
        language: system
        types: [python]
        files: ^(robconf|cli)/
        pass_filenames: false  # mypy checks the whole configured package, so imports are followed
