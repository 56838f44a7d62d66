"""Headless rendering: the Python API that scripts, notebooks and the CLI use."""

from __future__ import annotations

import os
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from himalaya.graph.state import CompileOptions


def validation_requested() -> bool:
    return os.environ.get("HIMALAYA_VALIDATION", "0") not in ("", "0", "false", "no")


@contextmanager
def open_context() -> Iterator[Any]:
    """The Vulkan context a one-shot command renders with (tests substitute theirs)."""
    from himalaya.app.errors import UsageError

    try:
        from himalaya.rhi.context import Context

        ctx = Context.create(validation=validation_requested())
    except OSError as exc:  # the vulkan package could not load libvulkan.so.1
        raise UsageError(
            f"Vulkan is not available ({exc}); run 'make setup' (as root the first time) "
            "to install the loader and a driver") from None
    try:
        yield ctx
    finally:
        ctx.destroy()


def render_pipeline(
    pipeline: str | Path,
    *,
    size: tuple[int, int] = (256, 256),
    frames: int = 1,
    overrides: Mapping[str, Mapping[str, Any]] | None = None,
    features: frozenset[str] = frozenset(),
    output: str | None = None,
    ctx: Any = None,
) -> np.ndarray:
    """Render ``frames`` frames headless and return ``output`` (the first by default)."""
    from himalaya.graph.executor import Executor

    if ctx is None:
        with open_context() as own:
            return render_pipeline(pipeline, size=size, frames=frames, overrides=overrides,
                                   features=features, output=output, ctx=own)
    options = CompileOptions(viewport=size, features=features, overrides=overrides or {})
    with Executor(ctx, pipeline, options) as ex:
        ex.render(frames)
        return ex.readback(output)
