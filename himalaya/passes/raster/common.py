"""What the mesh passes share: the vertex layout, bucket iteration, indirect offsets."""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any

from himalaya.graph.recording import PassRecording
from himalaya.rhi.pipelines import VertexAttribute, VertexBinding
from himalaya.scene.gpu.build import BUCKETS, CULL_MODES
from himalaya.scene.gpu.layout import VERTEX

VERTEX_BINDINGS = (VertexBinding(0, VERTEX.itemsize),)
VERTEX_ATTRIBUTES = tuple(
    VertexAttribute(i, 0, fmt, VERTEX.fields[name][1])
    for i, (name, fmt) in enumerate([
        ("position", "R32G32B32_SFLOAT"), ("normal", "R32G32B32_SFLOAT"), ("tangent", "rgba32f"),
        ("uv0", "rg32f"), ("uv1", "rg32f"), ("color", "rgba32f"),
    ])
)
COUNTS_BYTES = 64  # uint counts[16] before each view's commands (gpu_cull.comp)
COMMAND_BYTES = 20  # VkDrawIndexedIndirectCommand


def msaa(settings: Mapping[str, Any]) -> int:
    return int(settings.get("msaa", 1))


def scene_draws(settings: Mapping[str, Any]) -> int:
    """The scene's draw count, which the application puts into the settings so that
    command buffers can be sized at compile time."""
    return max(1, int(settings.get("scene_draws", 1)))


def view_stride_bytes(draws: int) -> int:
    return COUNTS_BYTES + draws * COMMAND_BYTES


def buckets(scene: Any, alpha_modes: tuple[str, ...]) -> Iterator[tuple[int, str, int, int]]:
    """(bucket index, cull mode, first draw, draw count) of the non-empty buckets."""
    if scene is None:
        return
    for i, ((alpha, cull), (first, count)) in enumerate(
            zip(BUCKETS, scene.bucket_ranges, strict=True)):
        if alpha in alpha_modes and count > 0:
            yield i, cull, first, count


def mesh_pipelines(setup: Any, frag: str | None, name: str,
                   defines: dict[str, str] | None = None, **options: Any) -> dict[str, Any]:
    """One pipeline of raster/mesh.vert and ``frag`` per cull mode, named ``name:cull``."""
    return {
        cull: setup.graphics(
            "raster/mesh.vert", frag, defines=defines, cull=cull,
            vertex_bindings=VERTEX_BINDINGS, vertex_attributes=VERTEX_ATTRIBUTES,
            name=f"{name}:{cull}", **options)
        for cull in CULL_MODES
    }


def record_mesh_pass(rec: PassRecording, pipelines: Mapping[str, Mapping[str, Any]],
                     draws: int, push: bytes | None = None) -> None:
    """The camera's draws of each alpha mode with that mode's pipelines (by cull mode);
    ``push``: push constants for every pipeline."""
    if rec.scene is None:
        return
    rec.scene.bind_geometry(rec.cmd)
    for alpha, by_cull in pipelines.items():
        draw_buckets(rec, by_cull, (alpha,), 0, draws, push)


def draw_buckets(
    rec: PassRecording, pipelines: Mapping[str, Any], alpha_modes: tuple[str, ...],
    view: int = 0, draws: int = 1, push: bytes | None = None,
) -> None:
    """One indirect-count draw per non-empty bucket, with the pipeline of its cull mode."""
    base = view * view_stride_bytes(draws)
    bound = None
    for index, cull, first, count in buckets(rec.scene, alpha_modes):
        pipeline = pipelines[cull]
        if pipeline is not bound:
            rec.bind(pipeline)
            if push is not None:
                rec.push_constants(pipeline, push)
            bound = pipeline
        rec.draw_indexed_indirect_count(
            "commands", base + COUNTS_BYTES + first * COMMAND_BYTES, base + index * 4, count)
