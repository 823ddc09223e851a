"""Property-based fuzzing (hypothesis, a few seconds): any mutation of a valid file
makes each loader either load or raise DataFormatError; any drawn argument makes each
array-taking binding either work or raise ValueError / TypeError. Nothing else, and
no crash. benchmarks/fuzz.py runs the same targets on >= 10,000 inputs each, in
subprocesses (where a crash is counted instead of ending the run)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from fuzz_targets import (  # noqa: E402
    BINDING_ERRORS,
    BINDINGS,
    LOADER_ERRORS,
    LOADERS,
    mutate,
)

FAST = settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


@pytest.fixture(scope="module")
def seeds(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[Path, bytes]]:
    out = {}
    for name, target in LOADERS.items():
        path = target.seed(tmp_path_factory.mktemp(name))
        out[name] = (path, path.read_bytes())
    return out


@pytest.mark.parametrize("name", sorted(LOADERS))
def test_seed_files_load(name: str, seeds) -> None:
    LOADERS[name].load(seeds[name][0])  # the fuzzing starts from valid files


@pytest.mark.parametrize("name", sorted(LOADERS))
@FAST
@given(seed=st.integers(0, 2**32 - 1), extra=st.binary(max_size=64))
def test_mutated_file_loads_or_is_a_data_format_error(name: str, seeds, seed, extra) -> None:
    path, data = seeds[name]
    target = LOADERS[name]
    mutated = mutate(data, np.random.default_rng(seed)) + extra
    if target.fix is not None:
        mutated = target.fix(mutated)
    path.write_bytes(mutated)
    try:
        target.load(path)
    except LOADER_ERRORS as exc:
        assert str(path) in str(exc)  # names the file
    finally:
        path.write_bytes(data)


@pytest.mark.parametrize("name", sorted(BINDINGS))
@FAST
@given(seed=st.integers(0, 2**32 - 1))
def test_drawn_arguments_work_or_are_value_or_type_errors(name: str, seed: int) -> None:
    try:
        BINDINGS[name](np.random.default_rng(seed))
    except BINDING_ERRORS:
        pass
