# pre-commit hooks: `pip install -e ".[test]" && pre-commit install` (CONTRIBUTING.md).
# Local hooks that call the tools the test extra installs: nothing is fetched
# when a hook runs, and the versions are the ones pyproject.toml pins.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check
        entry: ruff check --fix
        language: system
        types: [python]
      - id: ruff-format
        name: ruff format
        entry: ruff format
        language: system
        types: [python]
      - id: mypy
        name: mypy
        # the whole package, as configured in pyproject.toml (not just the staged files)
        entry: mypy
        language: system
        types: [python]
        pass_filenames: false
      - id: lint-imports
        name: import contracts
        # this checkout's code (src/), whichever copy of the package is installed
        entry: env PYTHONPATH=src lint-imports
        language: system
        types: [python]
        pass_filenames: false
