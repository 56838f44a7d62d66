"""The viewer's image picker: any graph image turned into a displayable rgba8 image.

The viewer inserts one ``image_view`` pass into the user's pipeline, wired
``reads: {source: <picked>}`` (or ``<picked>.history``) and ``writes: {out: <view>}``,
and composites ``<view>`` to the screen. The source may be anything a plan holds: HDR
radiance, MSAA colour or depth, a depth array (the shadow cascades), normals, a temporal
history, an already display-encoded rgba8 image.

What the source *is* decides the shader variant (samples: sampler2DMS, layers:
sampler2DArray; a depth image samples through the same float samplers as colour, its
value in ``.r``, so ``source_kind`` only picks the ``auto`` display), so those fields are
structural and must match the image: fill them with ``source_params(plan, name)`` from
the plan the picker lists. ``record`` checks them
against the bound image, so a mismatch is an error that says what to do, not a
validation message. The other fields reach the shader as they are, in the uniform block
``u_params`` (``uniform_params``), and the shader resolves ``auto`` the way
``display_mode`` does: changing how an image is shown rewrites the block and records
nothing.

How values become display values (written as display-encoded code values into an rgba8
UNORM image, like the tonemap pass's ``ldr``):

- colour (``rgb``, ``r``/``g``/``b``/``a``): ``clamp(v * scale, 0, 1)`` then sRGB-encoded,
  with ``scale = 2^exposure`` (times the frame's metered exposure when ``metered``). There
  is no tone curve on purpose: what clips is what is above display white. A
  display-encoded source (``source_encoded``: the rgba8 outputs of tonemap and of this
  pass) is shown as it is, exposure ignored, so picking ``ldr`` shows exactly the frame.
- ``normal``: ``n * 0.5 + 0.5`` written as code values (the normal-map convention).
- ``depth``: reverse-Z (1 at the near plane, 0 at infinity or the far plane), a grey ramp
  written as code values. ``log`` (the default for a single-layer depth): a perspective
  reverse-Z depth is ``near / distance``, so ``log(depth)`` is minus the log-distance:
  equal grey steps are equal distance *ratios*, and the near metre and the far hundred
  metres are both readable (a linear ramp of reverse-Z is white at the camera and black
  a few near-plane distances away). White is depth 1, black ``depth_decades`` decades
  below. ``linear`` (the default for a depth array, i.e. shadow cascades, whose
  orthographic depth is already linear in distance): ``depth_range`` maps to black..white.
- NaN or Inf in a displayed channel (of any MSAA sample) shows as magenta (1, 0, 1): the
  picker is how unwanted NaNs are found. Negative values clamp to 0. The output is
  never NaN.

Geometry: the output is viewport-sized; the source is point-sampled (each output pixel
shows the source texel under its centre). ``letterbox`` keeps the source's aspect, with
dark grey bars, so a square shadow map is not stretched. A layered source shows one
layer (``layer``) or, with ``layer: -1``, all layers tiled in a near-square grid.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Literal

from himalaya.graph.pass_api import Pass, PassParams, knob, structural
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.slots import ImageSpec, Slot, sampled, storage_write
from himalaya.rhi.formats import FORMATS

if TYPE_CHECKING:
    from himalaya.graph.plan import Plan

# Every format sampled as float: the shader declares float samplers. Integer images
# (r32ui, ...) would need usampler types; the compiler refuses them with a sentence
# naming the accepted formats instead of a validation error at bind time.
SOURCE_FORMATS = tuple(name for name, f in FORMATS.items() if f.numeric == "float")
# rgba8 images in the graph hold display-encoded values (tonemap's ldr, this pass's out)
ENCODED_FORMATS = ("rgba8", "bgra8")
# Passes whose output carries the same units as their input (a resolve averages samples):
# a source that reaches the tonemap's colour through one of them is radiance too.
UNIT_PRESERVING_TYPES = ("msaa_resolve",)
RADIANCE_READERS = (("tonemap", "color"),)

BAR_GREY = 0.08  # display value of the letterbox bars: not black, so black content shows


@register_pass("image_view")
class ImageView(Pass):
    kind = "compute"
    uniform_params = True

    class Params(PassParams):
        # -- the source, as the plan describes it (fill with source_params) -------------
        source_kind: Literal["color", "depth"] = structural(
            "color", "what the source holds: colour data, or a reverse-Z depth (a depth "
            "format, or a single-channel float image of depth); picks the 'auto' display")
        source_samples: Literal[1, 2, 4, 8] = structural(
            1, "MSAA samples of the source image (plan Resource.samples)")
        source_layers: int = structural(
            1, "array layers of the source image (plan Resource.layers)", ge=1, le=2048)
        source_channels: int = knob(
            4, "channels of the source format; 'auto' shows a one-channel image as grey",
            ge=1, le=4)
        source_encoded: bool = knob(
            False, "the source already holds display-encoded values (an rgba8 display "
            "image): shown as is, without exposure or sRGB encoding")
        # -- how to show it -------------------------------------------------------------
        mode: Literal["auto", "rgb", "r", "g", "b", "a", "normal", "depth"] = knob(
            "auto", "auto: depth sources as depth, one-channel images as grey, others as "
            "rgb; r/g/b/a: one channel as grey; normal: n*0.5+0.5; depth: reverse-Z ramp")
        layer: int = knob(
            -1, "array layer to show; -1 tiles every layer in a grid", ge=-1, le=2047)
        sample: int = knob(
            -1, "MSAA sample to show; -1 averages the samples", ge=-1, le=7)
        exposure: float = knob(
            0.0, "colour scale 2^EV before the clamp to [0, 1] (not for encoded sources)",
            unit="EV", ge=-32.0, le=32.0)
        metered: bool = knob(
            False, "also scale colour by the frame's metered exposure (GlobalUBO.exposure), "
            "as tonemap does: on for radiance, off for data (albedo, normals, AO)")
        depth_scale: Literal["auto", "log", "linear"] = knob(
            "auto", "depth ramp: log of reverse-Z (perspective depth; equal steps are "
            "equal distance ratios) or linear (orthographic shadow maps); auto: log for one "
            "layer, linear for arrays")
        depth_decades: float = knob(
            3.0, "log ramp: white at depth 1 (near plane), black this many decades lower",
            unit="decades", gt=0.0, le=38.0)
        depth_range: tuple[float, float] = knob(
            (0.0, 1.0), "linear ramp: the depths shown black and white")
        letterbox: bool = knob(
            True, "keep the source's aspect ratio (dark grey bars) instead of stretching")

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        return [
            # nearest: the shader texelFetches; the sampler only completes the descriptor.
            # A cube (a bake's probes) is seen as its faces, layers of a 2D array
            sampled("source", formats=SOURCE_FORMATS, sampler="nearest_clamp", view="array"),
            storage_write("out", ImageSpec("rgba8")),
        ]

    def setup(self, setup: PassSetup) -> None:
        p = self.params
        assert isinstance(p, ImageView.Params)
        defines = {"SAMPLES": str(p.source_samples),
                   "LAYERED": "1" if p.source_layers > 1 else "0",
                   "SOURCE_DEPTH": "1" if p.source_kind == "depth" else "0",
                   "BAR_GREY": repr(BAR_GREY)}
        self.pipeline = setup.compute("ui/image_view.comp", defines=defines)

    def record(self, rec: PassRecording) -> None:
        p = self.params
        assert isinstance(p, ImageView.Params)
        desc = rec.image("source").desc
        if (desc.samples, desc.layers) != (p.source_samples, p.source_layers):
            raise ValueError(
                f"image_view '{self.name}': the source has {desc.samples} sample(s) and "
                f"{desc.layers} layer(s) but params say {p.source_samples} and "
                f"{p.source_layers}; fill them with himalaya.passes.ui.image_view."
                "source_params(plan, name)")
        rec.bind(self.pipeline)
        rec.dispatch_image("out", local=(8, 8))


def display_mode(p: ImageView.Params) -> str:
    """What ``p.mode`` (and ``depth_scale``) resolve to: rgb, r/g/b/a, normal, depth_log
    or depth_linear, as display_mode() in shaders/ui/image_view.comp resolves them."""
    mode = p.mode
    if mode == "auto" and p.source_kind == "depth":
        mode = "depth"
    elif mode == "auto":
        mode = "r" if p.source_channels == 1 else "rgb"
    if mode == "depth":
        scale = p.depth_scale
        if scale == "auto":
            scale = "linear" if p.source_layers > 1 else "log"
        return f"depth_{scale}"
    return mode


def source_params(
    plan: Plan, name: str, params_of: Callable[[str], Mapping[str, Any]] | None = None
) -> dict[str, Any]:
    """The params of an image_view pass showing resource ``name`` (or ``name.history``)
    of ``plan``, as a dict for the pipeline doc's ``params:``: the structural source
    description plus the knobs that depend on what the image holds.

    By name, a one-channel image called ``*depth*`` is shown as depth and an image
    called ``*normal*`` as normals; everything else starts in ``mode: auto``.
    ``params_of`` (the executor's ``params_of``) lets ``metered`` follow the tonemap that
    reads the image: radiance is metered when the frame's own tonemap meters it. Raises
    ValueError for buffers and for formats the shader cannot sample."""
    from himalaya.graph.schema import split_history

    base, _ = split_history(name)
    r = plan.resource(base)
    if r.type != "image" or r.format is None:
        raise ValueError(f"'{base}' is a {r.type}, not an image: image_view shows images")
    if r.format not in SOURCE_FORMATS:
        raise ValueError(f"'{base}' is {r.format}: image_view samples float formats only "
                         f"({', '.join(SOURCE_FORMATS)})")
    fmt = FORMATS[r.format]
    # A resolved depth (r32f in raster.yaml) is colour to Vulkan but depth to the eye.
    is_depth = fmt.depth or (fmt.channels == 1 and "depth" in base.lower())
    tonemaps = [] if is_depth else _radiance_readers(plan, base)
    # normals are colour to Vulkan; by name, like depth (raster's normal, pt's normal)
    is_normal = not is_depth and fmt.channels >= 3 and "normal" in base.lower()
    metered = any(params_of is None or params_of(t).get("metered", True) for t in tonemaps)
    return {
        "source_kind": "depth" if is_depth else "color",
        "source_samples": r.samples,
        "source_layers": r.layers,
        "source_channels": fmt.channels,
        "source_encoded": r.format in ENCODED_FORMATS,
        "metered": metered,
        "mode": "normal" if is_normal else "auto",
    }


def _radiance_readers(plan: Plan, name: str, depth: int = 3) -> list[str]:
    """The tonemap passes whose colour reads ``name``, directly or through resolves: then
    its values are scene radiance, which needs the metered exposure to be seen."""
    found: list[str] = []
    for p in plan.passes:
        reads = [s for s in p.slots if s.resource == name and not s.history
                 and s.usage == "sampled"]
        if not reads:
            continue
        if any((p.type, s.slot) in RADIANCE_READERS for s in reads):
            found.append(p.name)
        elif p.type in UNIT_PRESERVING_TYPES and depth > 0:
            for s in p.slots:
                if s.resource and s.resource != name and s.usage in (
                        "storage_write", "color_attachment", "resolve"):
                    found += _radiance_readers(plan, s.resource, depth - 1)
    return found
