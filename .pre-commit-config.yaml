# The same pinned tools as scripts/lint.sh (pyproject.toml, extra "lint"), so that a
# hook and CI never disagree about what the project's configuration means.
repos:
  - repo: local
    hooks:
      - id: ruff
        name: ruff check
        entry: ruff check --fix
        language: python
        additional_dependencies: ["ruff==0.17.7"]
        types_or: [python, pyi]
        exclude: ^python/mavcore/_core\.pyi$
      - id: ruff-format
        name: ruff format
        entry: ruff format
        language: python
        additional_dependencies: ["ruff==0.17.7"]
        types_or: [python, pyi]
        exclude: ^python/mavcore/_core\.pyi$
      - id: clang-format
        name: clang-format
        entry: clang-format -i
        language: python
        additional_dependencies: ["clang-format==18.1.8"]
        types_or: [c++]
