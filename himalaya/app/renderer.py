"""The Python API for rendering a scene with a pipeline file: what the CLI, scripts and
notebooks use. It connects a scene, an environment and a camera to the graph executor;
it knows no pass (each pass takes what it needs from the scene and the frame data)."""

from __future__ import annotations

import contextlib
import logging
import math
import uuid
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from himalaya.app.errors import UsageError
from himalaya.app.pipeline_needs import (
    BAKE_FEATURE,
    find_bake_for,
    lightmap_uv_params,
    with_lightmap_uvs,
    with_probes,
)
from himalaya.graph.schema import PipelineDoc
from himalaya.graph.state import CompileOptions
from himalaya.scene.frame_lighting import write_scene_lighting
from himalaya.scene.scene_data import Light, SceneData

log = logging.getLogger("himalaya.app")
DEFAULT_PIPELINE = Path(__file__).resolve().parents[2] / "pipelines" / "raster.yaml"
# the sun of the procedural sky for scenes without a directional light: 40 degrees up
DEFAULT_SUN = np.array([-0.45, -0.64, -0.62])


def load_scene(scene: str | Path | SceneData | None) -> SceneData:
    if isinstance(scene, SceneData):
        return scene
    if scene is None:
        from himalaya.scene.default_scene import default_scene

        return default_scene()
    from himalaya.scene.gltf import load_gltf
    from himalaya.scene.gltf.errors import SceneError

    try:
        return load_gltf(Path(scene))
    except SceneError as exc:
        raise UsageError(str(exc)) from None


class Renderer:
    """``env``: ``"sky"`` (a procedural daylight sky matching the scene's sun), a Radiance
    .hdr file, an equirect numpy array (H, W, 3) of linear radiance, or None for none.
    ``camera``: index of a glTF camera, or None to
    frame the scene's bounds (the first glTF camera is used when the scene has one)."""

    def __init__(
        self,
        scene: str | Path | SceneData | None = None,
        pipeline: str | Path = DEFAULT_PIPELINE,
        *,
        size: tuple[int, int] = (1280, 720),
        env: str | Path | np.ndarray | None = "sky",
        camera: int | None = None,
        overrides: dict[str, dict[str, Any]] | None = None,
        settings: dict[str, Any] | None = None,
        ctx: Any = None,
        env_size: int = 256,
        present: bool = False,
        compose: Callable[[PipelineDoc], PipelineDoc] | None = None,
        random_order_seed: int | None = None,
        bake: str | Path = "auto",
    ) -> None:
        """``present``: the pipeline's first output is a swapchain image (the viewer);
        ``compose``: turns each loaded pipeline file into the document compiled (the
        viewer appends its overlay and image picker); ``random_order_seed``: passes of
        one level in a random order (CompileOptions), for tests; ``bake``: where a
        pipeline that reads a bake finds the scene's (``auto``: the cache's folder for
        the scene's content hash; ``none``: without one; else a folder)."""
        from himalaya.app.headless import open_context
        from himalaya.scene.gpu.gpu_scene import GpuScene
        from himalaya.scene.gpu.textures import SceneTextures

        cli_settings = dict((overrides or {}).get("settings", {}))  # --set settings.X=V
        wanted = {**cli_settings, **(settings or {})}
        self._source = load_scene(scene)  # as loaded, before any lightmap layout
        self._env = env
        self._wanted = wanted
        self._user_settings = dict(settings or {})
        self.bake_source = bake  # where this renderer looks for the scene's bake
        self.baked = find_bake_for(self._source, pipeline, env, bake)
        self.scene = self._prepared_scene(pipeline)
        self._stack = contextlib.ExitStack()
        self.ctx = ctx if ctx is not None else self._stack.enter_context(open_context())
        self.size = size
        self._textures = SceneTextures()
        self.gpu_scene = GpuScene(self.ctx, self.scene, self._textures)
        self.ibl = None
        self.pt_scene = None
        self._baked_light: Any = None
        self._dfg: Any = None  # an IBL only for its DFG table (no environment)
        self.sun: Light | None = None
        self._equirect: np.ndarray | None = None
        self._env_mean = 0.0  # the environment's mean radiance, for metering
        try:
            self._setup_lighting(env, env_size)
            self._upload_bake()
            features, settings = self._scene_options()
            self._options = CompileOptions(viewport=size, features=frozenset(features),
                                           overrides=overrides or {}, settings=settings,
                                           present=present,
                                           random_order_seed=random_order_seed)
            from himalaya.graph.compiler import PlanCache

            self._cache = PlanCache()
            self._compose = compose
            self.executor = None  # type: ignore[assignment]
            self.pipeline_file = Path(pipeline)
            self.executor = self._make_executor(pipeline, self._camera(camera))
        except BaseException:
            self._destroy_scene()
            self._stack.close()
            raise
        self._write_static_frame_data()

    def _prepared_scene(self, pipeline: str | Path) -> SceneData:
        """The loaded scene laid out as the pipeline (and the bake found) needs it."""
        scene = self.baked.scene if self.baked is not None else self._source
        return with_probes(with_lightmap_uvs(scene, pipeline, self._wanted), pipeline,
                           self._wanted)

    def _upload_bake(self) -> None:
        """The bake found into the persistent store, and the DFG table its specular lobe
        needs where there is no environment to have baked one."""
        if self.baked is None:
            return
        from himalaya.graph.executor.store import PersistentStore
        from himalaya.scene.gpu.baked_light import BakedLight

        self._baked_light = BakedLight(self.ctx, self.baked.bake,
                                       PersistentStore.of(self.ctx))
        if self.ibl is None and self._dfg is None:
            # the split sum's DFG terms do not depend on an environment: a black one's
            # bake gives them
            from himalaya.scene.ibl.baker import IBLBaker

            self._dfg = IBLBaker(self.ctx).bake_cached(
                np.zeros((8, 16, 3), np.float32), cube_size=16, irradiance_size=8,
                specular_mips=2)

    def _scene_options(self) -> tuple[set[str], dict[str, Any]]:
        """The features and settings the scene, its bake and the device give a compile."""
        features = set(self.scene.features())
        if self.ibl is not None:
            features.add("environment")
        if self.ctx.caps.ray_tracing:
            features.add("ray_tracing")
        # scene_token names this scene's content for persistent images made from it
        # (a bake's texel G-buffer): no other Renderer's scene shares it
        settings = {**self._user_settings, "scene_draws": self.gpu_scene.draw_count,
                    "scene_token": uuid.uuid4().hex}
        if self.baked is not None:
            features.add(BAKE_FEATURE)
            settings.update(self.baked.settings())
        if self.scene.lightmap is not None:  # what the lightmap passes size pages by
            settings["lightmap_pages"] = self.scene.lightmap.pages
            settings["lightmap_page_size"] = self.scene.lightmap.page_size
        if self.scene.probes:  # what the probe pass sizes its cube array by
            settings["probe_count"] = len(self.scene.probes)
        return features, settings

    # -- public API ------------------------------------------------------------------------

    def reload_bake(self, bake: str | Path = "auto") -> bool:
        """Look for the scene's bake again (one just made, or ``bake``'s folder) and go
        on with it, or without one where none fits; True when one is in use. The
        pipeline, camera and parameter changes stay; the GPU scene is built again (a
        bake's lightmap UVs split vertices)."""
        from himalaya.scene.gpu.gpu_scene import GpuScene

        baked = find_bake_for(self._source, self.pipeline_file, self._env, bake)
        if baked is None and self.baked is None:
            return False
        self.executor.wait_idle()
        old_scene, old_pt, old_executor = self.gpu_scene, self.pt_scene, self.executor
        if self._baked_light is not None:
            self._baked_light.release()
            self._baked_light = None
        self.baked = baked
        self.scene = self._prepared_scene(self.pipeline_file)
        self.gpu_scene = GpuScene(self.ctx, self.scene, self._textures)
        self.pt_scene = None
        self._upload_bake()
        features, settings = self._scene_options()
        self._options = replace(self._options, features=frozenset(features),
                                settings=settings, overrides=old_executor.options.overrides)
        self.executor = self._make_executor(self.pipeline_file, old_executor.camera)
        old_executor.destroy()
        if old_pt is not None:
            old_pt.destroy()
        old_scene.destroy()
        self._write_static_frame_data()
        return baked is not None

    def set_pipeline(self, pipeline: str | Path, *, keep_params: bool = False,
                     drop: tuple[str, ...] = ()) -> None:
        """Switch to (or reload) a pipeline file. A file that does not load or compile
        raises GraphError and leaves the current pipeline running. ``keep_params``: keep
        the parameter changes made since (a reload of the same file), except those of
        the passes named in ``drop``."""
        overrides = self.executor.options.overrides if keep_params else {}
        if drop:
            overrides = {k: v for k, v in overrides.items() if k not in drop}
        self._options = replace(self._options, viewport=self.size, overrides=overrides)
        # the new executor (and a first PtScene) rewrite the shared per-frame sets, which
        # the running frames bind
        self.executor.wait_idle()
        try:
            executor = self._make_executor(pipeline, self.executor.camera)
        except BaseException:
            self.executor.activate()
            raise
        old, self.executor = self.executor, executor
        old.destroy()
        self.pipeline_file = Path(pipeline)
        self._write_static_frame_data()
        if self.baked is None:
            # a pipeline that reads a bake, after one that did not (the viewer's switch
            # from the path tracer): the scene's bake, where it has one (reload_bake asks
            # whether the pipeline reads one and whether bake_source allows it)
            self.reload_bake(self.bake_source)

    def recompose(self, drop: tuple[str, ...] = ()) -> None:
        """Compile the current pipeline again through ``compose`` (its result changed);
        ``drop``: passes whose parameter changes no longer apply."""
        self.set_pipeline(self.pipeline_file, keep_params=True, drop=drop)

    @property
    def plan(self) -> Any:
        return self.executor.plan

    def render(self, frames: int = 1) -> np.ndarray:
        """The display image (the pipeline's first output) after ``frames`` frames."""
        self.executor.render(frames)
        return self.executor.readback()

    def path_tracer(self) -> Any:
        """The plan's accumulating path tracer (the pass with the ``radiance`` role), or
        None."""
        return self.plan.pass_with_role("radiance")

    def rejected_samples(self, samples: int) -> int:
        """NaN/Inf samples the path tracer rejected over ``samples`` samples per pixel
        (reads its radiance back: waits for the GPU)."""
        from himalaya.app.pt_output import rejected_samples

        pt = self.path_tracer()
        if pt is None:
            raise UsageError(f"{self.plan.file} has no path-tracing pass")
        radiance = self.executor.readback(dict(pt.roles)["radiance"])
        return rejected_samples(radiance, samples)

    def path_tracing_notes(self, samples: int) -> list[str]:
        """What a user must know about a path-traced result: rejected samples, a clamp."""
        pt = self.path_tracer()
        if pt is None:
            return []
        notes = [f"path tracer: {samples} samples per pixel, "
                 f"{self.rejected_samples(samples)} NaN/Inf samples rejected"]
        clamp = self.executor.params_of(pt.name).get("clamp", 0.0)
        if clamp:
            notes.append(f"path tracer: samples clamped to {clamp} (biased: not a reference)")
        return notes

    def denoised(self, hdr: bool) -> np.ndarray:
        """The path tracer's radiance denoised by OIDN with its albedo and normal AOVs:
        linear (h, w, 3) float32 when ``hdr``, else the display image."""
        from himalaya.scene.denoise import denoise

        color, albedo, normal = self.path_tracing_aovs()
        clean = denoise(color[..., :3], albedo=albedo[..., :3], normal=normal[..., :3])
        return clean if hdr else self.to_display(clean)

    def path_tracing_aovs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The path tracer's accumulated radiance, first-hit albedo and normal (h, w, 4)."""
        ex = self.executor
        return tuple(ex.readback(name)  # type: ignore[return-value]
                     for name in self.path_tracing_images().values())

    def path_tracing_images(self) -> dict[str, str]:
        """The graph images of the path tracer's radiance, albedo and normal, by slot."""
        pt = self.path_tracer()
        if pt is None:
            raise UsageError(f"denoising needs a path-tracing pipeline; {self.plan.file} "
                             "has none")
        roles = dict(pt.roles)
        missing = [r for r in ("radiance", "albedo", "normal") if r not in roles]
        if missing:
            raise UsageError(f"pass '{pt.name}' ({pt.type}) has no {', '.join(missing)} wired")
        return {role: roles[role] for role in ("radiance", "albedo", "normal")}

    def to_display(self, radiance: np.ndarray) -> np.ndarray:
        """Linear radiance as the pipeline's tonemap pass would show it (RGBA8), on the
        CPU: for images made outside the graph, such as a denoised one."""
        return self.display_transform()(radiance)

    def display_transform(self) -> Callable[[np.ndarray], np.ndarray]:
        """``to_display`` with today's exposure and operator fixed, callable on any thread
        (the viewer tonemaps a denoised image on the denoiser's worker)."""
        from himalaya.graph.registry import REGISTRY

        ex = self.executor
        shown = self.plan.pass_with_role("display_input")
        transform = None
        if shown is not None:
            cls = REGISTRY.get(shown.type)
            if cls is not None:
                transform = cls.display_transform(ex.pass_params(shown.name), ex.frame_data)
        if transform is None:
            raise UsageError(f"pipeline {self.plan.file} has no display pass (a pass with "
                             "the display_input role and a CPU display transform)")
        return transform

    def set_camera(self, index: int | None) -> None:
        """Switch to glTF camera ``index`` (None: the framing view); restarts histories."""
        self.executor.set_view(self._camera(index))

    def render_hdr(self, frames: int = 1) -> np.ndarray:
        """Linear HDR radiance before exposure and tonemapping: (h, w, 4) float32."""
        self.executor.render(frames)
        return self.executor.readback(self.hdr_resource())

    def hdr_resource(self) -> str:
        """The linear HDR image the display pass reads (its ``display_input`` role)."""
        resource = self.plan.role_resource("display_input")
        if resource is None:
            raise UsageError(f"pipeline {self.plan.file} has no display pass (tonemap) to "
                             "take HDR from")
        return resource

    def set(self, pass_name: str, **values: Any) -> None:
        self.executor.set_params(pass_name, **values)

    def resize(self, size: tuple[int, int], *, reframe: bool = True) -> None:
        """A new viewport size; ``reframe``: a new starting camera for its aspect (the
        viewer keeps its own camera instead). On failure the old size stays."""
        self.executor.resize(size)
        self.size = size
        self._options = replace(self._options, viewport=size)
        if reframe:
            self.executor.set_view(self._camera(None))

    def timings_ms(self) -> dict[str, float]:
        return self.executor.timings_ms()

    def close(self) -> None:
        if getattr(self, "executor", None) is not None:
            self.executor.destroy()
            self.executor = None  # type: ignore[assignment]
        self._destroy_scene()
        self._stack.close()

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- internals ---------------------------------------------------------------------------

    def _make_executor(self, pipeline: str | Path, camera: Any) -> Any:
        from himalaya.graph.executor import Executor
        from himalaya.graph.schema import load_pipeline

        doc = load_pipeline(pipeline)
        if self._compose is not None:
            doc = self._compose(doc)
        # one compile serves the question below and the executor (which compiles
        # against its store's contents: the imported bake)
        from himalaya.graph.executor.store import PersistentStore

        stored = PersistentStore.of(self.ctx).stored()
        plan = self._cache.get(doc, replace(self._options, stored=stored))
        if any(p.kind == "ray_tracing" for p in plan.passes):
            from himalaya.scene.gpu.pt_scene import PtScene

            # a pipeline that places lightmap texels bakes: what moves is not in its rays
            baking = lightmap_uv_params(pipeline, self._wanted) is not None
            if self.pt_scene is not None and self.pt_scene.static_only != baking:
                self.ctx.wait_idle()
                self.pt_scene.destroy()
                self.pt_scene = None
            if self.pt_scene is None:
                self.pt_scene = PtScene(self.ctx, self.gpu_scene, self._equirect,
                                        static_only=baking)
        return Executor(self.ctx, doc, self._options, scene=self.gpu_scene, camera=camera,
                        cache=self._cache)

    def _camera(self, index: int | None) -> Any:
        from himalaya.scene.camera import framing_view, scene_view

        aspect = self.size[0] / self.size[1]
        if index is not None:
            if not 0 <= index < len(self.scene.cameras):
                raise UsageError(
                    f"camera {index} does not exist (the scene has {len(self.scene.cameras)})")
            return scene_view(self.scene.cameras[index], aspect)
        if self.scene.cameras:
            return scene_view(self.scene.cameras[0], aspect)
        return framing_view(self.scene, aspect)

    def _setup_lighting(self, env: str | Path | np.ndarray | None, env_size: int) -> None:
        from himalaya.scene.environment import load_hdr, procedural_sky

        suns = [light for light in self.scene.lights if light.type == "directional"]
        self.sun = suns[0] if suns else None
        if env is None:
            return
        if isinstance(env, np.ndarray):
            equirect = np.asarray(env, np.float32)
        elif str(env) == "sky":
            direction = self.sun.direction if self.sun is not None else DEFAULT_SUN
            equirect, sun_light = procedural_sky(direction, width=4 * env_size // 2,
                                                 height=env_size)
            if self.scene.source == "builtin:default" and self.sun is not None:
                # the default scene's sun is the sky's: same colour and illuminance
                self.sun = replace(self.sun, color=tuple(sun_light.color),
                                   intensity=float(sun_light.illuminance))
        else:
            try:
                equirect = load_hdr(Path(env))
            except ValueError as exc:
                raise UsageError(str(exc)) from None
        from himalaya.scene.ibl.baker import IBLBaker

        self._equirect = equirect
        cube = max(16, 1 << int(math.log2(max(16, env_size))))
        self.ibl = IBLBaker(self.ctx).bake_cached(
            equirect, cube_size=cube, irradiance_size=max(8, cube // 8),
            specular_mips=min(6, int(math.log2(cube)) + 1))
        # clamped as the bake clamps (fp16's largest), in float64: a legal RGBE maximum
        # everywhere would overflow a float32 mean to infinity
        self._env_mean = float(np.mean(np.minimum(equirect, 65504.0), dtype=np.float64))

    def _write_static_frame_data(self) -> None:
        write_scene_lighting(self.executor.frame_data, self.scene.lights, self.sun, self.ibl,
                             self._env_mean)
        if self._dfg is not None:
            self.executor.frame_data["brdf_lut"] = self._dfg.brdf_lut_index

    def _destroy_scene(self) -> None:
        if self.ctx is None:
            return
        self.ctx.wait_idle()
        if self.pt_scene is not None:
            self.pt_scene.destroy()
            self.pt_scene = None
        for ibl in (self.ibl, self._dfg):
            if ibl is not None:
                ibl.destroy(self.ctx)
        self.ibl = self._dfg = None
        if getattr(self, "_baked_light", None) is not None:
            self._baked_light.release()
            self._baked_light = None
        if getattr(self, "gpu_scene", None) is not None:
            self.gpu_scene.destroy()
            self.gpu_scene = None  # type: ignore[assignment]
        self._textures.destroy()
