"""One configuration system for every capability: pydantic models read from and
written to YAML. Each area defines its own ``...Config(ConfigModel)``.

Options of the C++ core are declared once, in the C++ options struct, and described
once, in its binding (``def_readwrite(name, &Options::name, "doc")``): a
:class:`CoreConfig` names the bound struct in ``__core__`` and gets one field per bound
member, with the C++ default and the binding's docstring, without restating either. A
field added to the struct and bound appears in the Python and YAML configuration (and
in ``mavcore config dump``) with no Python edit. The Python class only adds what the
core cannot say: validation bounds (``core_field(ge=1)``) and options of the Python
side. :meth:`CoreConfig.to_core` fills the bound struct back, field by field.

Values come, from strongest to weakest, from: command-line flags, the YAML file
(``--config``), environment variables ``MAVCORE_<AREA>__<FIELD>[__<FIELD>...]`` (e.g.
``MAVCORE_SLAM__TRACKER__MIN_INLIERS=30``; parsed by pydantic-settings, as kiss-icp's
configuration is), and the defaults.
"""

from __future__ import annotations

import enum
from pathlib import Path
from typing import Any, ClassVar, Literal, TypeVar

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, create_model
from pydantic._internal._model_construction import ModelMetaclass
from pydantic.fields import FieldInfo
from pydantic_core import PydanticUndefined

from mavcore.atomic import write_text_atomic
from mavcore.errors import DataFormatError
from mavcore.io.textfiles import read_text_file

C = TypeVar("C", bound="ConfigModel")


def read_yaml(path: str | Path, what: str = "file") -> object:
    """Parse a YAML file; errors name the file (and the line of a syntax error).

    OpenCV-style ``%YAML:1.0`` directives (EuRoC sensor files) are tolerated."""
    path = Path(path)
    text = read_text_file(path, what)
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

    #: ``MAVCORE_<env_area>__...`` environment variables set fields (see :meth:`load`).
    env_area: ClassVar[str | None] = None

    @classmethod
    def from_yaml(cls: type[C], path: str | Path) -> C:
        """Load from a YAML file; errors name the file (and the line for YAML syntax)."""
        path = Path(path)
        return cls._validate(read_config_mapping(path), path)

    @classmethod
    def load(cls: type[C], path: str | Path | None = None) -> C:
        """The configuration a command runs with: the defaults, overridden by the
        environment (``MAVCORE_<AREA>__FIELD``), overridden by the YAML file ``path``."""
        data = environment_overrides(cls)
        source: Path | None = None
        if path is not None:
            source = Path(path)
            data = _deep_merge(data, read_config_mapping(source))
        return cls._validate(data, source)

    @classmethod
    def _validate(cls: type[C], data: dict[str, Any], path: Path | None) -> C:
        try:
            return cls.model_validate(data)
        except ValidationError as exc:
            problems = "; ".join(
                f"{'.'.join(str(p) for p in err['loc'])}: {err['msg']}" for err in exc.errors()
            )
            where = path if path is not None else Path(f"$MAVCORE_{cls.env_area or ''}")
            raise DataFormatError(where, f"invalid configuration: {problems}") from None

    def to_yaml(self, path: str | Path | None = None) -> str:
        """YAML text of this configuration (written to ``path`` when given)."""
        text = yaml.safe_dump(self.model_dump(mode="json"), sort_keys=False)
        if path is not None:
            write_text_atomic(path, text)
        return text


def read_config_mapping(path: Path) -> dict[str, Any]:
    """A configuration file's YAML mapping (empty file: no values)."""
    data = read_yaml(path, "configuration file") or {}
    if not isinstance(data, dict):
        raise DataFormatError(path, "configuration must be a YAML mapping")
    return data


def _deep_merge(base: dict[str, Any], top: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in top.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _deep_merge(out[key], value)
        else:
            out[key] = value
    return out


def environment_overrides(model: type[ConfigModel]) -> dict[str, Any]:
    """The values that ``MAVCORE_<AREA>__<FIELD>[__<FIELD>]`` environment variables give
    the fields of ``model`` (nested sections separated by ``__``, case-insensitive),
    read by pydantic-settings; {} when the model has no ``env_area``."""
    if model.env_area is None:
        return {}
    from pydantic_settings import BaseSettings, EnvSettingsSource, SettingsConfigDict

    class Settings(BaseSettings):  # the model's fields, read from the environment
        model_config = SettingsConfigDict(
            env_prefix=f"MAVCORE_{model.env_area}__",
            env_nested_delimiter="__",
            case_sensitive=False,
            extra="ignore",
        )

    fields = {name: (f.annotation, f) for name, f in model.model_fields.items()}
    settings = create_model("Settings", __base__=Settings, **fields)  # type: ignore[call-overload]
    return dict(EnvSettingsSource(settings)())


# ----------------------------------------------------------------------------- core options


class _CoreField:
    def __init__(self, constraints: dict[str, Any]):
        self.constraints = constraints


def core_field(**constraints: Any) -> Any:
    """A :class:`CoreConfig` field whose default and description come from the bound C++
    struct; ``constraints`` are pydantic's (``ge``, ``gt``, ``le``, ...)."""
    return _CoreField(constraints)


def core_members(core_type: type, instance: Any = None) -> dict[str, tuple[Any, str]]:
    """The bound members of a C++ options struct: name -> (default, docstring). The
    defaults are those of ``instance`` when given: a struct nested in another one takes
    the defaults its parent gives it (TrackerOptions sets its own corner options)."""
    default = core_type() if instance is None else instance
    return {
        name: (getattr(default, name), attr.__doc__ or "")
        for name, attr in vars(core_type).items()
        if isinstance(attr, property) and not name.startswith("_")
    }


def enum_names(enum_type: Any) -> tuple[str, ...]:
    """YAML names of a bound C++ enum's values: ``DEPTH_FIRST_FRAME`` -> ``depth-first-frame``."""
    return tuple(name.lower().replace("_", "-") for name in enum_type.__members__)


def _is_struct(value: Any) -> bool:
    """A bound C++ struct (it has bound members), not a number or an enum."""
    return any(isinstance(a, property) for a in vars(type(value)).values()) and not hasattr(
        type(value), "__members__"
    )


def _annotation(value: Any) -> Any:
    if isinstance(value, str):
        return str
    if isinstance(value, (list, tuple)):
        return list[type(value[0])] if value else list  # type: ignore[misc]
    if isinstance(value, bool):
        return bool
    if isinstance(value, int) and not isinstance(value, enum.Enum):
        return int
    if isinstance(value, float):
        return float
    if hasattr(type(value), "__members__"):  # a pybind11 enum
        return Literal[enum_names(type(value))]  # type: ignore[valid-type]
    raise TypeError(f"no configuration type for a bound member of type {type(value).__name__}")


def _yaml_value(value: Any) -> Any:
    if hasattr(type(value), "__members__") and hasattr(value, "name"):
        return value.name.lower().replace("_", "-")
    return value


def _core_value(current: Any, value: Any) -> Any:
    """``value`` as the bound member whose present value is ``current`` expects it."""
    if hasattr(type(current), "__members__"):
        return type(current).__members__[str(value).upper().replace("-", "_")]
    return value


class _CoreConfigMeta(ModelMetaclass):
    """Adds one field per bound member of ``__core__`` (and of the nested structs named in
    ``__core_flatten__``) before pydantic builds the model."""

    def __new__(mcs, name: str, bases: tuple[type, ...], namespace: dict[str, Any], **kwargs: Any):
        core = namespace.get("__core__")
        module = namespace.get("__module__", __name__)
        if core is not None:
            annotations = dict(namespace.get("__annotations__", {}))
            exclude = set(namespace.get("__core_exclude__", ()))
            flatten: dict[str, dict[str, str]] = namespace.get("__core_flatten__", {})
            generated: dict[str, Any] = {}
            for member, (default, doc) in core_members(
                core, namespace.get("__core_default__")
            ).items():
                if member in flatten:
                    for sub, (sub_default, sub_doc) in core_members(type(default), default).items():
                        field = flatten[member].get(sub, f"{member.rstrip('s')}_{sub}")
                        generated[field] = (sub_default, sub_doc)
                elif member not in exclude:
                    generated[member] = (default, doc)
            ordered: dict[str, Any] = {}
            for field, (default, doc) in generated.items():
                declared = namespace.get(field, PydanticUndefined)
                if field not in annotations and _is_struct(default):
                    # A nested struct nobody declared: its own section, generated alike.
                    section = _CoreConfigMeta(
                        "".join(p.title() for p in field.split("_")) + "Config",
                        (CoreConfig,),
                        {
                            "__core__": type(default),
                            "__core_default__": default,  # the parent's defaults for it
                            "__doc__": doc,
                            "__module__": module,
                        },
                    )
                    ordered[field] = section
                    namespace[field] = Field(default_factory=section, description=doc)
                    continue
                ordered[field] = annotations.pop(field, None) or _annotation(default)
                if isinstance(declared, FieldInfo):  # written out in full: taken as it is
                    continue
                constraints = declared.constraints if isinstance(declared, _CoreField) else {}
                if not isinstance(declared, _CoreField) and declared is not PydanticUndefined:
                    default = declared  # a plain Python default replaces the C++ one
                namespace[field] = Field(_yaml_value(default), description=doc, **constraints)
            namespace["__annotations__"] = {**annotations, **ordered}
        return super().__new__(mcs, name, bases, namespace, **kwargs)


class CoreConfig(ConfigModel, metaclass=_CoreConfigMeta):
    """A configuration section mirroring a bound C++ options struct (see the module
    docstring). Subclasses set ``__core__`` (the bound struct), and may set
    ``__core_default__`` (the instance whose values are the defaults, for a struct
    nested in another: ``_core.SlamOptions().tracker``),
    ``__core_exclude__`` (members not exposed) and ``__core_flatten__`` (a nested struct's
    members as fields of this section: ``{"corners": {"threshold": "corner_threshold"}}``,
    unnamed ones get the prefix ``corner_``)."""

    __core__: ClassVar[type | None] = None
    __core_default__: ClassVar[Any] = None  # defaults from this instance (None: core())
    __core_exclude__: ClassVar[tuple[str, ...]] = ()
    __core_flatten__: ClassVar[dict[str, dict[str, str]]] = {}

    def to_core(self) -> Any:
        """The bound C++ struct with every member this section sets."""
        core_type = type(self).__core__
        if core_type is None:
            raise TypeError(f"{type(self).__name__} mirrors no C++ options struct")
        return self.fill_core(core_type())

    def fill_core(self, target: Any) -> Any:
        """Set ``target``'s bound members from this section's fields; returns ``target``."""
        fields = type(self).model_fields
        flatten = type(self).__core_flatten__
        for member, (default, _) in core_members(type(target)).items():
            if member in flatten:
                nested = getattr(target, member)
                for sub in core_members(type(default)):
                    field = flatten[member].get(sub, f"{member.rstrip('s')}_{sub}")
                    current = getattr(nested, sub)
                    setattr(nested, sub, _core_value(current, getattr(self, field)))
                setattr(target, member, nested)  # pybind11 returns a copy of a nested struct
            elif member in fields:
                value = getattr(self, member)
                current = getattr(target, member)
                if isinstance(value, CoreConfig):
                    setattr(target, member, value.fill_core(current))
                else:
                    setattr(target, member, _core_value(current, value))
        return target


def documented_yaml(config: ConfigModel, indent: int = 0) -> str:
    """YAML of ``config`` with every field's description as a comment above it."""
    lines: list[str] = []
    pad = " " * indent
    for name, info in type(config).model_fields.items():
        value = getattr(config, name)
        description = info.description
        section_doc = type(value).__doc__ if isinstance(value, ConfigModel) else None
        if not description and section_doc:
            description = section_doc.strip().splitlines()[0]
        if description:
            for line in description.splitlines():
                lines.append(f"{pad}# {line.strip()}")
        if isinstance(value, ConfigModel):
            lines.append(f"{pad}{name}:")
            lines.append(documented_yaml(value, indent + 2).rstrip("\n"))
        else:
            dumped = yaml.safe_dump(
                {name: config.model_dump(mode="json", include={name})[name]},
                sort_keys=False,
                default_flow_style=True,
                width=1000,
            ).strip()
            lines.append(f"{pad}{dumped.removeprefix('{').removesuffix('}')}")
    return "\n".join(lines) + "\n"
