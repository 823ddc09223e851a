"""One configuration system for every capability: pydantic models read from and
written to YAML. Each area defines its own ``...Config(ConfigModel)``."""

from __future__ import annotations

from pathlib import Path
from typing import TypeVar

import yaml
from pydantic import BaseModel, ConfigDict, ValidationError

from mavcore.atomic import write_text_atomic
from mavcore.errors import DataFormatError

C = TypeVar("C", bound="ConfigModel")


def read_yaml(path: str | Path, what: str = "file") -> object:
    """Parse a YAML file; errors name the file (and the line of a syntax error).

    OpenCV-style ``%YAML:1.0`` directives (EuRoC sensor files) are tolerated."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise DataFormatError(path, f"{what} not found") from None
    except OSError as exc:
        raise DataFormatError(path, f"cannot read {what}: {exc.strerror}") from None
    if text.startswith("%YAML:"):
        text = "#" + text  # keeps line numbers
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = None if mark is None else mark.line + 1
        raise DataFormatError(path, f"invalid YAML: {exc}", line) from None


class ConfigModel(BaseModel):
    """Base of mavcore's configuration models: unknown keys are errors, not ignored."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True)

    @classmethod
    def from_yaml(cls: type[C], path: str | Path) -> C:
        """Load from a YAML file; errors name the file (and the line for YAML syntax)."""
        path = Path(path)
        data = read_yaml(path, "configuration file") or {}
        if not isinstance(data, dict):
            raise DataFormatError(path, "configuration must be a YAML mapping")
        try:
            return cls.model_validate(data)
        except ValidationError as exc:
            problems = "; ".join(
                f"{'.'.join(str(p) for p in err['loc'])}: {err['msg']}" for err in exc.errors()
            )
            raise DataFormatError(path, f"invalid configuration: {problems}") from None

    def to_yaml(self, path: str | Path | None = None) -> str:
        """YAML text of this configuration (written to ``path`` when given)."""
        text = yaml.safe_dump(self.model_dump(mode="json"), sort_keys=False)
        if path is not None:
            write_text_atomic(path, text)
        return text
