"""The pass plugin API: what a pass declares and the hooks the executor calls."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, ClassVar, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from himalaya.graph.slots import Slot

if TYPE_CHECKING:
    from himalaya.graph.recording import FrameUpdate, PassRecording, PassSetup

PassKind = Literal["graphics", "compute", "ray_tracing", "transfer"]
FLOAT32_MAX = float(np.finfo(np.float32).max)


class PassParams(BaseModel):
    """Base of every pass's knobs. Fields carry units and ranges; see `knob`/`structural`."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True)

    @classmethod
    def structural_fields(cls) -> tuple[str, ...]:
        return tuple(
            name
            for name, f in cls.model_fields.items()
            if isinstance(f.json_schema_extra, dict) and f.json_schema_extra.get("structural")
        )

    def structural_key(self) -> tuple[tuple[str, Any], ...]:
        return tuple((n, getattr(self, n)) for n in self.structural_fields())

    @model_validator(mode="after")
    def _finite_floats(self) -> PassParams:
        """Every float reaches a shader as a float32: NaN, infinities and values past
        its range are refused (a field may opt out with json_schema_extra non_finite)."""
        for name, info in type(self).model_fields.items():
            extra = info.json_schema_extra if isinstance(info.json_schema_extra, dict) else {}
            if extra.get("non_finite"):
                continue
            value = getattr(self, name)
            values = value if isinstance(value, tuple) else (value,)
            for v in values:
                if isinstance(v, float) and not (math.isfinite(v) and abs(v) <= FLOAT32_MAX):
                    raise ValueError(f"{name} must be a finite float32 (|x| <= 3.4e38), "
                                     f"not {v!r}")
        return self


def knob(default: Any, description: str, *, unit: str = "", **constraints: Any) -> Any:
    """A parameter that only changes uniforms: the graph stays as it is."""
    return Field(default, description=description, json_schema_extra={"unit": unit}, **constraints)


def structural(default: Any, description: str, *, unit: str = "", **constraints: Any) -> Any:
    """A parameter that changes the graph (slots, formats, sizes): changing it recompiles."""
    return Field(
        default,
        description=description,
        json_schema_extra={"unit": unit, "structural": True},
        **constraints,
    )


class Pass:
    """Base class of pass plugins; register subclasses with ``@register_pass("type")``.

    ``declare`` lists the slots (pure, used by the compiler without a GPU); ``setup``
    builds pipelines once per compiled plan; ``record`` records one frame's commands and
    sees only the resources its slots declared, already bound.
    """

    type_name: ClassVar[str] = ""
    kind: ClassVar[PassKind] = "compute"
    requires: ClassVar[tuple[str, ...]] = ()
    # A pass with side effects (writes outside the graph) is never culled.
    side_effects: ClassVar[bool] = False
    # A graphics pass that opens its own rendering scopes (e.g. one per shadow cascade).
    manual_rendering: ClassVar[bool] = False
    # A pass whose commands change every frame (a UI overlay): the executor records it
    # anew each frame, in a command buffer of its own, and replays everything else.
    records_every_frame: ClassVar[bool] = False
    # What an application may ask of this pass without knowing its type: role -> slot.
    # Roles used by Himalaya's applications: "display_input" (the linear HDR image a
    # display transform reads) and "display" (its result); "radiance", "albedo" and
    # "normal" (an accumulating renderer's mean radiance and first-hit AOVs).
    roles: ClassVar[Mapping[str, str]] = {}
    # The non-structural Params reach the shaders as a std140 block (himalaya.graph.
    # uniforms), bound after the slots as "params": a change rewrites it, no re-record.
    uniform_params: ClassVar[bool] = False
    Params: ClassVar[type[PassParams]] = PassParams

    def __init__(self, name: str, params: PassParams, settings: Mapping[str, Any]) -> None:
        self.name = name
        self.params = params
        self.settings = settings

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        raise NotImplementedError(f"pass type '{cls.type_name}' declares no slots")

    @classmethod
    def disabled_reason(cls, params: PassParams) -> str | None:
        """Why these params make the pass a no-op, or None. A pass with a reason is culled
        with it, as one whose ``requires`` fail; by default, one whose Params have a
        structural ``enabled`` set false. Read structural fields only: a knob's change
        does not recompile, so it cannot switch a pass off."""
        if "enabled" in params.structural_fields() and params.enabled is False:  # type: ignore[attr-defined]
            return "params say enabled: false"
        return None

    def setup(self, setup: PassSetup) -> None:
        """Create pipelines and pass-owned buffers. Called once per compiled plan."""

    def record(self, rec: PassRecording) -> None:
        raise NotImplementedError(f"pass type '{self.type_name}' does not record")

    def frame_update(self, frame: FrameUpdate) -> None:
        """Per-frame host work before the frame is submitted: fill the pass's
        ``host_uniform`` slots (``frame.write``) from the camera and the scene. Keep it
        cheap."""

    @classmethod
    def display_transform(
        cls, params: PassParams, frame_data: Any
    ) -> Callable[[np.ndarray], np.ndarray] | None:
        """For a pass with the ``display_input`` role: the same mapping on the CPU, from
        linear radiance (h, w, >= 3) to the display image, with today's parameters and
        GlobalUBO values fixed (for images made outside the graph, e.g. denoised ones)."""
        return None

    def set_params(self, params: PassParams) -> None:
        """Non-structural parameter change: takes effect from the next recorded frame."""
        self.params = params
