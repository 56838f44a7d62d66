"""The pipeline file schema (pydantic) and its loader with file/line/field errors."""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, get_args, get_origin

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from himalaya.graph.errors import GraphError, GraphErrors
from himalaya.graph.subresources import Selection, parse_wiring
from himalaya.graph.yaml_source import YamlSource, load_yaml, load_yaml_file

NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
HISTORY_SUFFIX = ".history"
MAX_IMAGE_SIZE = 16384  # texels on a side: what Vulkan devices are required to reach
MAX_PASSES = 1024  # far beyond any frame; a bound on what a hostile file can make us do
# pydantic appends the union member it tried to an error's location
_UNION_TAGS = frozenset({"str", "float", "int", "bool", "RelativeSize"})


def _is_union_tag(part: object) -> bool:
    return isinstance(part, str) and (
        part in _UNION_TAGS or re.match(r"^(tuple|literal|list|dict)\[", part) is not None)


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class RelativeSize(_Strict):
    """A size that is a fraction of another graph image's (``{of: hdr, scale: 0.5}``)."""

    of: str
    scale: float = Field(1.0, gt=0, le=16)

    @field_validator("of")
    @classmethod
    def _of(cls, v: str) -> str:
        if not NAME.match(v):
            raise ValueError(f"'{v}' is not a valid resource name")
        return v


class ResourceSpec(_Strict):
    """Overrides of a graph resource's description (the producing pass gives the rest)."""

    format: str | None = None
    size: RelativeSize | str | float | tuple[int, int] | None = Field(
        None, description="'viewport', 'half', 'quarter', a scale factor, [width, height] "
        "or {of: RESOURCE, scale: S}"
    )
    samples: Literal[1, 2, 4, 8] | None = None
    layers: int | None = Field(None, ge=1, le=2048)
    mips: int | Literal["full"] | None = Field(
        None, description="mip count, or 'full' for a chain down to 1x1")
    cube: bool | None = Field(None, description="cube-compatible (layers a multiple of 6)")

    @field_validator("mips")
    @classmethod
    def _mips(cls, v: object) -> object:
        if isinstance(v, int) and v < 1:
            raise ValueError("mips must be at least 1 (or 'full')")
        return v

    @field_validator("size", "layers", "cube", mode="before")
    @classmethod
    def _no_bools(cls, v: object, info: Any) -> object:
        # YAML's true would pass as scale 1 or 1 layer; for cube, a 1 would pass as true
        name = info.field_name
        if name == "cube" and v is not None and not isinstance(v, bool):
            raise ValueError(f"cube must be true or false, not {v!r}")
        if name != "cube" and isinstance(v, bool):
            raise ValueError(f"{name} cannot be {str(v).lower()}")
        return v

    @field_validator("size")
    @classmethod
    def _size(cls, v: object) -> object:
        if isinstance(v, str) and v not in ("viewport", "half", "quarter"):
            raise ValueError("size must be 'viewport', 'half', 'quarter', a scale or [w, h]")
        if isinstance(v, tuple) and not all(1 <= d <= MAX_IMAGE_SIZE for d in v):
            raise ValueError(f"an image is 1 to {MAX_IMAGE_SIZE} texels wide and high, "
                             f"not {v[0]}x{v[1]}")
        if isinstance(v, float | int) and not isinstance(v, bool) and not 0 < v <= 16:
            raise ValueError("a size scale must be in (0, 16]")
        return v


class PassSpec(_Strict):
    type: str
    params: dict[str, Any] = Field(default_factory=dict)
    reads: dict[str, str] = Field(default_factory=dict)
    writes: dict[str, str] = Field(default_factory=dict)
    when: str | None = None
    queue: Literal["auto", "graphics", "async_compute"] = "auto"
    repeat: dict[str, tuple[int | str, int | str]] | None = Field(None, description=(
        "{INDEX: [first, last]}: the pass once per index value (himalaya.graph.repeat)"))

    @model_validator(mode="after")
    def _wiring(self) -> PassSpec:
        for section in (self.reads, self.writes):
            for slot, wired in section.items():
                # the range after '@' is checked where the slot's line is known (validate);
                # a repeated pass's {expressions} are filled in before that
                res = wired.partition("@")[0]
                if self.repeat:
                    res = re.sub(r"\{[^{}]*\}", "0", res)
                base = res[: -len(HISTORY_SUFFIX)] if res.endswith(HISTORY_SUFFIX) else res
                if not NAME.match(base):
                    raise ValueError(f"'{wired}' (slot {slot}) is not a valid resource name")
        return self


class KnownSettings(BaseModel):
    """The settings Himalaya's passes and executor read, checked where the file (or
    --set settings.NAME) gives them; any other setting is free for when: expressions."""

    # strict: the compiler and the passes read the values as given, not as validated, so
    # a lax "no" for aliasing would pass here and then be a true string there
    model_config = ConfigDict(extra="allow", strict=True)

    msaa: Literal[1, 2, 4, 8] = 1
    shadow_cascades: int = Field(4, ge=1, le=4)
    aliasing: bool = True
    jitter: bool = False
    async_compute: bool = True
    scene_draws: int = Field(1, ge=0)

    @field_validator("msaa", mode="before")
    @classmethod
    def _msaa(cls, v: object) -> object:
        # a Literal compares by equality, strict or not: true and 4.0 would pass
        if isinstance(v, bool) or not isinstance(v, int):
            raise PydanticCustomError("literal_error", "Input should be 1, 2, 4 or 8")
        return v


class PersistentSpec(_Strict):
    """A resource that outlives plans: made once per content and kept (a baked IBL, a
    lightmap atlas), imported by name by other pipelines."""

    key: list[str] = Field(default_factory=list, description=(
        "settings whose values identify the content (with the resource's description "
        "and its writers' parameters): when one changes, the writers run again"))


class PipelineSpec(_Strict):
    pipeline: str
    description: str = ""
    settings: dict[str, bool | int | float | str] = Field(
        default_factory=dict, description="a boolean, a number or a string")
    resources: dict[str, ResourceSpec] = Field(default_factory=dict)
    persistent: dict[str, PersistentSpec] = Field(default_factory=dict)
    imports: list[str] = Field(default_factory=list, description=(
        "persistent resources made by other pipelines that this one reads"))
    passes: dict[str, PassSpec]
    outputs: list[str] = Field(min_length=1)

    @field_validator("passes")
    @classmethod
    def _names(cls, v: dict[str, PassSpec]) -> dict[str, PassSpec]:
        if not v:
            raise ValueError("a pipeline needs at least one pass")
        if len(v) > MAX_PASSES:
            raise ValueError(f"{len(v)} passes: a pipeline has at most {MAX_PASSES}")
        for name in v:
            if not NAME.match(name):
                # the loader points the error at this key's line (see _from_source)
                raise PydanticCustomError(
                    "pass_name", "'{name}' is not a valid pass name (letters, digits, _)",
                    {"name": name})
        return v


@dataclass(frozen=True)
class PipelineDoc:
    """A validated pipeline file with the line numbers of its elements."""

    spec: PipelineSpec
    source: YamlSource
    content_hash: str

    @property
    def file(self) -> str:
        return self.source.file

    def error(self, loc: tuple[str | int, ...], message: str) -> GraphError:
        return self.source.error(loc, message)


def _from_source(source: YamlSource) -> PipelineDoc:
    if not isinstance(source.data, dict):
        raise GraphError("a pipeline file must be a mapping", file=source.file, line=1)
    try:
        spec = PipelineSpec.model_validate(source.data)
    except ValidationError as exc:
        errors = []
        # a value no member of a union took: one line for the field instead of one per
        # member tried, from the member whose shape it has (a mapping for {of:, scale:})
        # if one got past the top level, else saying what the field accepts
        unions: dict[tuple[str | int, ...], list[tuple[tuple[str | int, ...], Any]]] = {}
        for err in exc.errors():
            loc = tuple(p for p in err["loc"] if not str(p).startswith("function-"))
            tag = next((i for i, p in enumerate(loc) if _is_union_tag(p)), None)
            if tag is not None:
                inner = (*loc[:tag], *(p for p in loc[tag + 1:] if not _is_union_tag(p)))
                unions.setdefault(loc[:tag], []).append((inner, err))
                continue
            msg = err["msg"].removeprefix("Value error, ")
            if err["type"] == "extra_forbidden":
                msg = f"unknown field '{loc[-1]}'"
            elif err["type"] == "missing":
                msg = f"missing required field '{loc[-1]}'"
            elif err["type"] == "pass_name":
                loc = ("passes", str((err.get("ctx") or {}).get("name", "")))
            errors.append(source.error(loc, msg))
        for field, tried in unions.items():
            deep = [(inner, err) for inner, err in tried if len(inner) > len(field)]
            if deep:
                inner, err = deep[0]
                errors.append(source.error(inner, err["msg"].removeprefix("Value error, ")))
            else:
                errors.append(source.error(field, _union_message(field, tried[0][1])))
        raise GraphErrors(errors) from None
    digest = hashlib.blake2b(source.text.encode(), digest_size=16).hexdigest()
    return PipelineDoc(spec, source, digest)


def _union_message(field: tuple[str | int, ...], err: Any) -> str:
    description = _field_description(PipelineSpec, field)
    value = err.get("input")
    shown = repr(value) if len(repr(value)) <= 60 else repr(value)[:57] + "..."
    accepted = f": expected {description}" if description else ""
    return f"{shown} is not an accepted value{accepted}"


def _field_description(model: type[BaseModel], loc: tuple[str | int, ...]) -> str:
    """The description of the model field at ``loc`` (through dict and list values)."""
    annotation: Any = model
    description = ""  # a dict's or list's: what its values are
    for part in loc:
        if isinstance(annotation, type) and issubclass(annotation, BaseModel):
            info = annotation.model_fields.get(str(part))
            if info is None:
                return ""
            description = info.description or ""
            annotation = info.annotation
        elif get_origin(annotation) in (dict, list):
            annotation = get_args(annotation)[-1]
        else:
            return ""
    return description


def load_pipeline(path: str | Path) -> PipelineDoc:
    return _from_source(load_yaml_file(path))


def parse_pipeline(text: str, file: str = "<string>") -> PipelineDoc:
    return _from_source(load_yaml(text, file))


def split_wiring(wired: str) -> tuple[str, bool, Selection]:
    """``name[.history][@range]`` as (name, reads history, subresource range)."""
    res, selection = parse_wiring(wired)
    name, history = split_history(res)
    return name, history, selection


def split_history(resource: str) -> tuple[str, bool]:
    if resource.endswith(HISTORY_SUFFIX):
        return resource[: -len(HISTORY_SUFFIX)], True
    return resource, False
