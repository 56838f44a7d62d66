"""Parameter panels drawn from a pass's pydantic ``Params`` model.

Two layers, so that everything but the drawing is testable without a window:
- `widgets_for`: a pure widget model (`WidgetSpec`) derived from the field types, the
  ``ge/le/gt/lt`` constraints and the ``unit``/``structural`` extras `knob`/`structural`
  attach;
- `draw_params`: draws those widgets with Dear ImGui in the current window and returns
  only the values the user changed, already validated by the model.

Saving them to the pipeline file is `himalaya.app.viewer.param_yaml`.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import math
import typing
from collections.abc import Callable, Collection, Mapping
from typing import Any, Literal

import annotated_types as at
from pydantic import ValidationError
from pydantic.fields import FieldInfo
from ruamel.yaml import YAML

from himalaya.app.viewer.param_yaml import flow_yaml, plain
from himalaya.graph.pass_api import PassParams

WidgetKind = Literal[
    "slider_float", "drag_float", "slider_int", "drag_int", "checkbox", "combo",
    "color3", "color4", "vec2", "vec3", "vec4", "text",
]

STRUCTURAL_SUFFIX = " (recompiles)"
# A float range wider than this many decades gets a logarithmic slider: linearly, its
# small values would all sit in the first pixel.
LOG_DECADES = 3.0
_INT32 = (-(2**31), 2**31 - 1)  # ImGui's int widgets hold C ints
_FLOAT32_MAX = 3.4028234663852886e38
_COLOUR_WORDS = ("color", "colour")


@dataclasses.dataclass(frozen=True)
class WidgetSpec:
    """How one field is edited. ``min``/``max`` are the widget's (inclusive) limits, ``None``
    where the model sets none; exclusive bounds (gt/lt) are nudged inside."""

    name: str
    kind: WidgetKind
    label: str
    unit: str = ""
    description: str = ""
    min: float | None = None
    max: float | None = None
    options: tuple[Any, ...] = ()  # combo choices, in the model's order
    structural: bool = False
    logarithmic: bool = False
    default: Any = None

    @functools.cached_property  # drawn every frame; a spec never changes
    def tooltip(self) -> str:
        parts = [self.description] if self.description else []
        if self.unit:
            parts.append(f"unit: {self.unit}")
        if self.min is not None or self.max is not None:
            parts.append(f"range: {_fmt_bound(self.min)} .. {_fmt_bound(self.max)}")
        parts.append(f"default: {self.default!r}")
        if self.structural:
            parts.append("changing it recompiles the graph")
        return "\n".join(parts)


# -- the widget model ----------------------------------------------------------------------


@functools.cache
def widgets_for(params_cls: type[PassParams]) -> tuple[WidgetSpec, ...]:
    """One widget per field, in declaration order. Cached: panels are drawn every frame."""
    structural = set(params_cls.structural_fields())
    return tuple(
        _spec(name, info, name in structural) for name, info in params_cls.model_fields.items()
    )


def _spec(name: str, info: FieldInfo, structural: bool) -> WidgetSpec:
    extra = info.json_schema_extra if isinstance(info.json_schema_extra, dict) else {}
    unit = str(extra.get("unit", "") or "")
    label = name.replace("_", " ") + (STRUCTURAL_SUFFIX if structural else "")
    base = WidgetSpec(name=name, kind="text", label=label, unit=unit,
                      description=info.description or "", structural=structural,
                      default=info.get_default(call_default_factory=True))
    ann = info.annotation
    origin = typing.get_origin(ann)
    if ann is bool:
        return _with(base, kind="checkbox")
    if origin is Literal:
        return _with(base, kind="combo", options=typing.get_args(ann))
    if isinstance(ann, type) and issubclass(ann, enum.Enum):
        return _with(base, kind="combo", options=tuple(ann))
    if ann is int:
        return _int_spec(base, info)
    if ann is float:
        return _float_spec(base, info)
    if origin is tuple:
        return _vector_spec(base, typing.get_args(ann))
    return base  # str and anything unknown: edited as text


def _with(spec: WidgetSpec, **changes: Any) -> WidgetSpec:
    return dataclasses.replace(spec, **changes)


@dataclasses.dataclass(frozen=True)
class _Bounds:
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False  # gt rather than ge
    hi_open: bool = False  # lt rather than le


def _bounds(info: FieldInfo) -> _Bounds:
    b = _Bounds()
    for m in info.metadata:
        if isinstance(m, at.Ge):
            b = dataclasses.replace(b, lo=float(m.ge), lo_open=False)
        elif isinstance(m, at.Gt):
            b = dataclasses.replace(b, lo=float(m.gt), lo_open=True)
        elif isinstance(m, at.Le):
            b = dataclasses.replace(b, hi=float(m.le), hi_open=False)
        elif isinstance(m, at.Lt):
            b = dataclasses.replace(b, hi=float(m.lt), hi_open=True)
    return b


def _int_spec(base: WidgetSpec, info: FieldInfo) -> WidgetSpec:
    b = _bounds(info)
    lo = None if b.lo is None else b.lo + b.lo_open
    hi = None if b.hi is None else b.hi - b.hi_open
    # A slider needs both ends, and ImGui's ints are 32-bit: anything wider is dragged.
    if lo is None or hi is None or lo < _INT32[0] or hi > _INT32[1]:
        return _with(base, kind="drag_int", min=lo, max=hi)
    # Counts (samples, layers) spanning decades; an index range from -1 stays linear.
    return _with(base, kind="slider_int", min=lo, max=hi,
                 logarithmic=lo >= 0 and _log_scale(max(lo, 1.0), hi, base.default))


def _float_spec(base: WidgetSpec, info: FieldInfo) -> WidgetSpec:
    b = _bounds(info)
    lo, hi = b.lo, b.hi
    # Keep an exclusive bound out of the slider's reach, by a millionth of the range.
    step = 1e-6 * ((hi - lo) if lo is not None and hi is not None else
                   max(abs(lo or 0.0), abs(hi or 0.0), 1.0))
    if lo is not None and b.lo_open:
        lo += step
    if hi is not None and b.hi_open:
        hi -= step
    if lo is None or hi is None:
        return _with(base, kind="drag_float", min=lo, max=hi)
    return _with(base, kind="slider_float", min=lo, max=hi,
                 logarithmic=_log_scale(lo, hi, base.default))


def _log_scale(lo: float, hi: float, default: Any) -> bool:
    """Whether [lo, hi] spans more than LOG_DECADES decades. A range that starts at (or
    crosses) zero is measured from the default's magnitude, the scale the knob was
    designed around."""
    top = max(abs(lo), abs(hi))
    if lo > 0.0:
        bottom = lo
    elif hi < 0.0:
        bottom = abs(hi)
    else:
        bottom = abs(float(default)) if isinstance(default, int | float) and default else 1.0
    return top > 0.0 and math.log10(top / bottom) > LOG_DECADES


def _vector_spec(base: WidgetSpec, args: tuple[Any, ...]) -> WidgetSpec:
    if Ellipsis in args or not 2 <= len(args) <= 4 or any(a not in (float, int) for a in args):
        return base
    colourish = any(w in f"{base.name} {base.description}".lower() for w in _COLOUR_WORDS)
    if colourish and len(args) in (3, 4):
        return _with(base, kind=f"color{len(args)}")
    return _with(base, kind=f"vec{len(args)}")


# -- drawing -------------------------------------------------------------------------------


def draw_params(pass_name: str, params: PassParams,
                structural_names: Collection[str] = (),
                hidden: Collection[str] = ()) -> dict[str, Any]:
    """Draw ``params``' widgets in the current ImGui window; return {field: new value} for
    the fields the user changed this frame, validated (an invalid value is never returned).
    ``structural_names`` marks more fields as recompiling, on top of the model's own;
    ``hidden`` fields are not drawn (values the application sets)."""
    from imgui_bundle import imgui

    raw: dict[str, Any] = {}
    imgui.push_id(pass_name)
    try:
        for spec in widgets_for(type(params)):
            if spec.name in hidden:
                continue
            if spec.name in structural_names and not spec.structural:
                spec = _with(spec, structural=True, label=spec.label + STRUCTURAL_SUFFIX)
            changed, value = _DRAW[spec.kind](spec, getattr(params, spec.name))
            imgui.set_item_tooltip(spec.tooltip)
            if changed:
                raw[spec.name] = from_widget(spec, value)
    finally:
        imgui.pop_id()
    return validated_changes(params, raw)


def from_widget(spec: WidgetSpec, value: Any) -> Any:
    """Turn what an ImGui widget returned into the field's Python value."""
    if spec.kind == "combo":
        return spec.options[int(value)]
    if spec.kind in ("color3", "color4", "vec2", "vec3", "vec4"):
        n = int(spec.kind[-1])
        items = [getattr(value, c) for c in "xyzw"[:n]] if hasattr(value, "x") else list(value)
        return tuple(_tidy(float(v)) for v in items)
    if spec.kind in ("slider_float", "drag_float"):
        return _tidy(float(value))
    if spec.kind in ("slider_int", "drag_int"):
        return int(value)
    if spec.kind == "checkbox":
        return bool(value)
    return value


def validated_changes(params: PassParams, changes: Mapping[str, Any]) -> dict[str, Any]:
    """The entries of ``changes`` that the model accepts and that differ from ``params``,
    as the model stores them (coerced). Each is checked on its own, so one bad value does
    not hide the others."""
    cls = type(params)
    current = params.model_dump()
    out: dict[str, Any] = {}
    for name, value in changes.items():
        try:
            # A plain dict, not model_copy(update=...): model_copy skips validation.
            checked = cls.model_validate({**current, name: value})
        except ValidationError:
            continue
        new = getattr(checked, name)
        if new != getattr(params, name):
            out[name] = new
    return out


def _tidy(x: float) -> float:
    """ImGui edits float32: 0.1 comes back as 0.10000000149. Round to float32's precision
    so saved YAML reads 0.1."""
    return float(f"{x:.7g}") if math.isfinite(x) else x


def _format(spec: WidgetSpec, base: str) -> str:
    unit = spec.unit.replace("%", "%%")  # the format string is printf's
    return f"{base} {unit}" if unit else base


def _float_format(spec: WidgetSpec) -> str:
    if spec.logarithmic or spec.min is None or spec.max is None:
        return _format(spec, "%.4g")
    # Enough decimals to see a hundredth of the range.
    span = max(spec.max - spec.min, 1e-30)
    return _format(spec, f"%.{max(3, math.ceil(-math.log10(span)) + 2)}f")


def _slider_flags(spec: WidgetSpec) -> int:
    from imgui_bundle import imgui

    flags = imgui.SliderFlags_.always_clamp  # ctrl+click typing stays in range too
    if spec.logarithmic:
        flags |= imgui.SliderFlags_.logarithmic
    return int(flags)


def _drag_speed(spec: WidgetSpec) -> float:
    # About a hundredth of the value's own scale per pixel.
    d = spec.default
    return 0.01 * max(abs(float(d)), 1.0) if isinstance(d, int | float) else 0.01


def _draw_slider_float(spec: WidgetSpec, value: Any) -> tuple[bool, Any]:
    from imgui_bundle import imgui

    assert spec.min is not None and spec.max is not None
    return imgui.slider_float(_id(spec), float(value), spec.min, spec.max,
                              _float_format(spec), _slider_flags(spec))


def _draw_drag_float(spec: WidgetSpec, value: Any) -> tuple[bool, Any]:
    from imgui_bundle import imgui

    # ImGui drags are unbounded only when min >= max; one bound needs the other at the end.
    lo = -_FLOAT32_MAX if spec.min is None else spec.min
    hi = _FLOAT32_MAX if spec.max is None else spec.max
    if spec.min is None and spec.max is None:
        lo = hi = 0.0
    return imgui.drag_float(_id(spec), float(value), _drag_speed(spec), lo, hi,
                            _float_format(spec), int(imgui.SliderFlags_.always_clamp))


def _draw_slider_int(spec: WidgetSpec, value: Any) -> tuple[bool, Any]:
    from imgui_bundle import imgui

    assert spec.min is not None and spec.max is not None
    return imgui.slider_int(_id(spec), int(value), int(spec.min), int(spec.max),
                            _format(spec, "%d"), _slider_flags(spec))


def _draw_drag_int(spec: WidgetSpec, value: Any) -> tuple[bool, Any]:
    from imgui_bundle import imgui

    if not _INT32[0] <= int(value) <= _INT32[1]:
        return _draw_text(spec, value)  # beyond a C int: typed instead
    lo = _INT32[0] if spec.min is None else int(max(spec.min, _INT32[0]))
    hi = _INT32[1] if spec.max is None else int(min(spec.max, _INT32[1]))
    return imgui.drag_int(_id(spec), int(value), max(_drag_speed(spec), 0.2), lo, hi,
                          _format(spec, "%d"), int(imgui.SliderFlags_.always_clamp))


def _draw_checkbox(spec: WidgetSpec, value: Any) -> tuple[bool, Any]:
    from imgui_bundle import imgui

    return imgui.checkbox(_id(spec), bool(value))


def _draw_combo(spec: WidgetSpec, value: Any) -> tuple[bool, Any]:
    from imgui_bundle import imgui

    names = [str(o.value if isinstance(o, enum.Enum) else o) for o in spec.options]
    current = spec.options.index(value) if value in spec.options else 0
    return imgui.combo(_id(spec), current, names)


def _draw_color(spec: WidgetSpec, value: Any) -> tuple[bool, Any]:
    from imgui_bundle import imgui

    # Linear radiance, not sRGB bytes: float display and values above 1.
    flags = int(imgui.ColorEditFlags_.float | imgui.ColorEditFlags_.hdr)
    if spec.kind == "color3":
        return imgui.color_edit3(_id(spec), [float(v) for v in value], flags)
    return imgui.color_edit4(_id(spec), imgui.ImVec4(*(float(v) for v in value)), flags)


def _draw_vector(spec: WidgetSpec, value: Any) -> tuple[bool, Any]:
    from imgui_bundle import imgui

    floats = [float(v) for v in value]
    if spec.kind == "vec2":
        return imgui.input_float2(_id(spec), imgui.ImVec2(*floats))
    if spec.kind == "vec3":
        return imgui.input_float3(_id(spec), floats)
    return imgui.input_float4(_id(spec), imgui.ImVec4(*floats))


def _draw_text(spec: WidgetSpec, value: Any) -> tuple[bool, Any]:
    from imgui_bundle import imgui

    if isinstance(value, str):
        return imgui.input_text(_id(spec), value, int(imgui.InputTextFlags_.enter_returns_true))
    # A type without a widget: typed as YAML, checked by the model.
    changed, text = imgui.input_text(_id(spec), flow_yaml(plain(value)),
                                     int(imgui.InputTextFlags_.enter_returns_true))
    if not changed:
        return False, value
    try:
        return True, YAML(typ="safe").load(text)
    except Exception:  # half-typed YAML: nothing to apply yet
        return False, value


def _id(spec: WidgetSpec) -> str:
    return f"{spec.label}##{spec.name}"


_DRAW: dict[str, Callable[[WidgetSpec, Any], tuple[bool, Any]]] = {
    "slider_float": _draw_slider_float,
    "drag_float": _draw_drag_float,
    "slider_int": _draw_slider_int,
    "drag_int": _draw_drag_int,
    "checkbox": _draw_checkbox,
    "combo": _draw_combo,
    "color3": _draw_color,
    "color4": _draw_color,
    "vec2": _draw_vector,
    "vec3": _draw_vector,
    "vec4": _draw_vector,
    "text": _draw_text,
}


def _fmt_bound(x: float | None) -> str:
    return "-inf" if x is None else f"{x:g}"
