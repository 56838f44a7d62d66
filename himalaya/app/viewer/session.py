"""What a viewer session can do, without a window: switch pipelines, change and save
parameters, pick a graph image, apply file edits. The panels call these; so do the tests.

Every action that can fail (a broken YAML, a shader that does not compile, a parameter
out of range) keeps the last good plan running and leaves its message in ``errors``,
under its topic ("pipeline", "shader", "params") until that topic succeeds again.
"""

from __future__ import annotations

import logging
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from himalaya.app.viewer.compose import PICK_PASS, VIEWER_PASSES, Pick, compose, pick_for
from himalaya.graph.errors import GraphError
from himalaya.rhi.shaders import STAGES, ShaderCompileError

log = logging.getLogger("himalaya.viewer")
PIPELINES_ROOT = Path(__file__).resolve().parents[3] / "pipelines"
# OSError: the pipeline file was deleted or cannot be written
FAILURES = (GraphError, ShaderCompileError, ValidationError, ValueError, KeyError, OSError)
HISTORY = 120  # frames of timing history in the plot
SHADER_SUFFIXES = frozenset({*STAGES, ".glsl"})  # stage sources and their includes


@dataclass
class Composer:
    """The renderer's ``compose`` hook: the viewer's passes around a user's pipeline."""

    target_format: str = "bgra8"
    pick: Pick | None = None

    def __call__(self, doc: Any) -> Any:
        return compose(doc, target_format=self.target_format, pick=self.pick)


@dataclass
class Message:
    text: str
    when: float = field(default_factory=time.monotonic)


@dataclass
class TimingHistory:
    """GPU ms per pass and host ms per frame over the last HISTORY frames."""

    gpu: dict[str, deque[float]] = field(default_factory=dict)
    host: deque[float] = field(default_factory=lambda: deque(maxlen=HISTORY))

    def add(self, gpu_ms: dict[str, float], host_ms: float) -> None:
        self.host.append(host_ms)
        for name, ms in gpu_ms.items():
            self.gpu.setdefault(name, deque(maxlen=HISTORY)).append(ms)

    def clear(self) -> None:
        self.gpu.clear()
        self.host.clear()


def pipeline_files(root: Path = PIPELINES_ROOT) -> list[Path]:
    """The pipeline files a user can switch between: top-level ones first."""
    files = sorted(root.glob("*.yaml")) + sorted(root.glob("*/*.yaml"))
    return [f for f in files if f.is_file()]


class ViewerSession:
    def __init__(self, renderer: Any, composer: Composer) -> None:
        self.renderer = renderer
        self.composer = composer
        self.errors: dict[str, Message] = {}
        self.notices: list[Message] = []
        self.timings = TimingHistory()
        self.recompiles = 0
        self.bake: Any = None  # the background bake (BackgroundBake), once started
        self._bake_seen: str | None = None  # the ended state poll_bake acted on
        self._bake_folder: str | Path = "auto"
        self.bake_args: tuple[str, ...] = ()  # more `himalaya bake` arguments (tests)

    # -- reading -------------------------------------------------------------------------

    @property
    def executor(self) -> Any:
        return self.renderer.executor

    @property
    def plan(self) -> Any:
        return self.renderer.plan

    @property
    def pipeline_file(self) -> Path:
        return Path(self.renderer.pipeline_file)

    def user_passes(self) -> list[Any]:
        """The plan's passes that come from the user's file (not the viewer's own)."""
        return [p for p in self.plan.passes if p.name not in VIEWER_PASSES]

    def last_error(self) -> str | None:
        if not self.errors:
            return None
        return max(self.errors.values(), key=lambda m: m.when).text

    # -- actions -------------------------------------------------------------------------

    def switch_pipeline(self, path: str | Path) -> bool:
        """Run another pipeline file; on failure the current one keeps running."""
        pick, self.composer.pick = self.composer.pick, None
        if self._attempt(lambda: self.renderer.set_pipeline(path), f"switch to {path}",
                         "pipeline"):
            self.timings.clear()
            return True
        self.composer.pick = pick
        return False

    def reload_pipeline(self) -> bool:
        """The pipeline file changed on disk: compile it again (its values win over the
        panel's unsaved ones)."""
        ok = self._attempt(lambda: self.renderer.set_pipeline(self.pipeline_file),
                           f"reload {self.pipeline_file.name}", "pipeline")
        if not ok and self.composer.pick is not None:
            # the file may no longer produce the picked image: show the output instead
            self.composer.pick = None
            ok = self._attempt(lambda: self.renderer.set_pipeline(self.pipeline_file),
                               f"reload {self.pipeline_file.name}", "pipeline")
        return ok

    def set_param(self, pass_name: str, **values: Any) -> bool:
        """A panel change: uniforms only, or a recompile for structural fields."""
        return self._attempt(lambda: self.renderer.set(pass_name, **values),
                             f"set {pass_name}", "params")

    def reset_params(self, pass_name: str) -> bool:
        """Back to what the pipeline file says (and the model's defaults elsewhere)."""
        from himalaya.app.viewer.param_yaml import yaml_params

        def reset() -> None:
            ex = self.executor
            cls = type(ex.pass_params(pass_name))
            target = cls.model_validate(yaml_params(self.pipeline_file, pass_name))
            current = ex.params_of(pass_name)
            changed = {k: v for k, v in target.model_dump().items() if current.get(k) != v}
            if changed:
                ex.set_params(pass_name, **changed)

        return self._attempt(reset, f"reset {pass_name}", "params")

    def save_params(self, pass_name: str) -> bool:
        """Write the pass's current values into the pipeline file."""
        from himalaya.app.viewer.param_yaml import save_params_to_yaml

        values = self.executor.params_of(pass_name)
        ok = self._attempt(lambda: save_params_to_yaml(self.pipeline_file, pass_name, values),
                           f"save {pass_name}", "params")
        if ok:
            self.notices.append(Message(f"saved {pass_name} to {self.pipeline_file.name}"))
        return ok

    def pick(self, resource: str | None, **view_params: Any) -> bool:
        """Show a graph image (None: the pipeline's output) in the main view."""
        old = self.composer.pick
        try:
            self.composer.pick = (
                pick_for(self.plan, resource, self._params_of, **view_params)
                if resource is not None else None)
        except (KeyError, ValueError) as exc:
            self.errors["pick"] = Message(f"pick {resource}: {exc}")
            return False
        # the previous image's view settings (a sample, a layer) do not carry over
        if self._attempt(lambda: self.renderer.recompose(drop=(PICK_PASS,)),
                         f"show {resource or 'output'}", "pick"):
            self.errors.pop("params", None)
            return True
        self.composer.pick = old
        return False

    def apply_file_changes(self, paths: set[Path]) -> None:
        """Edited files from the watcher: the running pipeline file recompiles; shaders
        rebuild the pipelines that include them."""
        paths = {p.resolve() for p in paths}
        if self.pipeline_file.resolve() in paths:
            self.reload_pipeline()
        shaders = [p for p in paths if p.suffix in SHADER_SUFFIXES]
        if shaders:
            self.reload_shaders(shaders)

    def reload_shaders(self, paths: list[Path]) -> bool:
        ctx = self.renderer.ctx
        affected: set[Path] = set()
        for p in paths:
            affected |= ctx.shaders.on_change(p)
        if not affected:
            return True
        errors = ctx.pipelines.reload_stale()
        self.executor.rerecord()
        if errors:
            self.errors["shader"] = Message("\n".join(str(e) for e in errors))
        else:
            self.notices.append(Message(f"reloaded {', '.join(sorted(p.name for p in paths))}"))
            self.errors.pop("shader", None)
        return not errors

    # -- the scene's bake, in the background ------------------------------------------

    def can_bake(self) -> str | None:
        """None when the scene on screen can be baked in the background, else why not."""
        source = self.renderer.scene.source
        if source != "builtin:default" and not Path(source).is_file():
            return "the scene is not a file a bake process could load"
        return None

    def start_bake(self, extra: tuple[str, ...] = ()) -> bool:
        """`himalaya bake` of the scene in a process of its own; ``poll_bake`` switches
        to the result when it ends. ``extra``: more `himalaya bake` arguments."""
        from himalaya.app.background_bake import BackgroundBake
        from himalaya.scene.bake_store import default_bake_dir
        from himalaya.scene.content_hash import scene_content_hash

        why = self.can_bake()
        if why is not None or (self.bake is not None and self.bake.state() == "running"):
            return False
        self._bake_seen = None
        r = self.renderer
        source = r.scene.source
        # into the folder the renderer reads (--bake DIR), else the cache's for the scene
        named = str(r.bake_source) not in ("auto", "none")
        out = Path(r.bake_source) if named else default_bake_dir(scene_content_hash(r._source))
        self._bake_folder = out if named else "auto"
        self.bake = BackgroundBake(None if source == "builtin:default" else source, r._env,
                                   out, extra or self.bake_args)
        self.notices.append(Message(f"baking the scene in the background into {out}"))
        return True

    def poll_bake(self) -> str | None:
        """Once a frame: when the background bake has ended, render with its result (or
        say why not). Returns its state, None when there is none."""
        if self.bake is None:
            return None
        state = self.bake.state()
        if state == "running" or self._bake_seen == state:
            return state
        self._bake_seen = state
        if state == "done":
            ok = self._attempt(self._use_bake, "use the new bake", "bake")
            if ok:
                self.notices.append(Message("the bake is done: rendering with it"
                                            if self.renderer.baked is not None else
                                            "the bake is done, but this pipeline does not "
                                            "read one"))
        elif state == "failed":
            self.errors["bake"] = Message(f"the bake failed: {self.bake.last_line()} "
                                          f"(log: {self.bake.log_path})")
        return state

    def _use_bake(self) -> None:
        pick, self.composer.pick = self.composer.pick, None  # its image may be gone
        try:
            self.renderer.reload_bake(self._bake_folder)
        except BaseException:
            self.composer.pick = pick
            raise

    # -- internals -----------------------------------------------------------------------

    def _params_of(self, pass_name: str) -> dict[str, Any]:
        return self.executor.params_of(pass_name)

    def _attempt(self, action: Any, what: str, topic: str) -> bool:
        rebuilds = self.executor.rebuilds
        executor = self.executor
        try:
            action()
        except FAILURES as exc:
            log.error("%s failed: %s", what, exc)
            self.errors[topic] = Message(str(exc))
            return False
        if self.executor is not executor or self.executor.rebuilds != rebuilds:
            self.recompiles += 1
        self.errors.pop(topic, None)
        return True

