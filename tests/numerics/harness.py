"""Runs a numerics harness shader over a batch of rows: one invocation per row, one
dispatch per batch, so a test module pays for one pipeline bind and one readback.

Every harness shader (``shaders/tests/numerics_*.comp``) reads rows of ``ROW`` and
writes two vec4 per row (``OUT``); ``head[0]`` picks the function, ``head[1:]`` carry
integer arguments and ``a``..``d`` float ones. A test builds named cases, runs the batch
and compares each case's outputs with ``reference.py`` evaluated on the float32 inputs
that were actually sent.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

ROW = np.dtype(
    [("head", "<u4", 4), ("a", "<f4", 4), ("b", "<f4", 4), ("c", "<f4", 4), ("d", "<f4", 4)]
)
OUT = np.dtype([("x", "<f4", 4), ("y", "<f4", 4)])
LOCAL_SIZE = 64  # local_size_x of every numerics shader


@dataclass
class Case:
    """A contiguous run of rows calling one function; ``out`` is filled by ``Batch.run``."""

    name: str
    rows: np.ndarray
    out: np.ndarray | None = None

    def arg(self, field_name: str, width: int | None = None) -> np.ndarray:
        """A float argument as sent (float32 rounded), widened to float64."""
        values = self.rows[field_name].astype(np.float64)
        return values if width is None else values[:, :width]

    def ints(self) -> np.ndarray:
        return self.rows["head"][:, 1:]

    def result(self, field_name: str = "x", width: int | None = None) -> np.ndarray:
        assert self.out is not None, f"case '{self.name}' has not been run"
        values = self.out[field_name].astype(np.float64)
        return values if width is None else values[:, :width]

    def raw(self, field_name: str = "x") -> np.ndarray:
        """The output's float32 bits, for bit-exact comparisons."""
        assert self.out is not None, f"case '{self.name}' has not been run"
        return self.out[field_name].view(np.uint32)


def _columns(values: Any, n: int) -> np.ndarray:
    """(n, k<=4) float32 from an array, a row broadcast to n, or a scalar."""
    arr = np.asarray(values, dtype=np.float32)
    if arr.ndim == 0:
        arr = np.full((n, 1), arr, np.float32)
    elif arr.ndim == 1:
        # a length-n vector is one column; anything else is one row for every invocation
        arr = arr[:, None] if arr.shape[0] == n else np.broadcast_to(arr, (n, arr.size))
    if arr.shape[0] != n or arr.shape[1] > 4:
        raise ValueError(f"argument of shape {arr.shape} does not fit {n} rows of vec4")
    return arr


@dataclass
class Batch:
    shader: str  # relative to shaders/, e.g. "tests/numerics_brdf.comp"
    cases: dict[str, Case] = field(default_factory=dict)

    def add(self, name: str, op: int, n: int, *, ints: Any = None, **floats: Any) -> Case:
        """``n`` rows of function ``op``; keyword arrays fill the float fields a..d."""
        if name in self.cases:
            raise ValueError(f"duplicate case '{name}'")
        rows = np.zeros(n, ROW)
        rows["head"][:, 0] = op
        if ints is not None:
            values = np.asarray(ints, dtype=np.uint64).astype(np.uint32)
            values = values.reshape(n, -1) if values.ndim else np.full((n, 1), values)
            rows["head"][:, 1 : 1 + values.shape[1]] = values
        for key, values in floats.items():
            cols = _columns(values, n)
            rows[key][:, : cols.shape[1]] = cols
        case = Case(name, rows)
        self.cases[name] = case
        return case

    def run(self, ctx: Any, *, standard_sets: bool = False) -> dict[str, Case]:
        """One dispatch over every case's rows. ``standard_sets`` also binds sets 0 and 1
        (scene, frame and bindless textures) for shaders that call product code reading
        them; the caller has filled them."""
        from himalaya.rhi import vk
        from himalaya.rhi.commands import readback_buffer
        from himalaya.rhi.push_descriptors import PushDescriptorWriter

        rows = np.concatenate([c.rows for c in self.cases.values()])
        n = len(rows)
        res = ctx.resources
        storage = vk.VK_BUFFER_USAGE_STORAGE_BUFFER_BIT
        src = res.create_buffer(f"{self.shader}:in", rows.nbytes, storage, "upload")
        dst = res.create_buffer(
            f"{self.shader}:out",
            n * OUT.itemsize,
            storage | vk.VK_BUFFER_USAGE_TRANSFER_SRC_BIT,
            "device",
        )
        try:
            res.buffer(src).mapped[: rows.nbytes] = rows.view(np.uint8)
            kinds = ("storage_buffer", "storage_buffer")
            pipe = ctx.pipelines.compute(self.shader, push_kinds=kinds)
            writer = PushDescriptorWriter(ctx, kinds, [src, dst])

            def record(cmd: Any) -> None:
                pipe.bind(cmd)
                if standard_sets:
                    ctx.descriptors.bind_standard_sets(cmd, pipe.bind_point, pipe.layout, 0)
                writer.push(cmd, pipe.bind_point, pipe.layout)
                vk.lib.vkCmdDispatch(cmd, (n + LOCAL_SIZE - 1) // LOCAL_SIZE, 1, 1)

            ctx.commands.immediate(record)
            out = readback_buffer(ctx, dst).view(OUT)
        finally:
            res.destroy(src)
            res.destroy(dst)
        # batches usually run in module fixtures, outside the per-test validation guard
        if ctx.validation.messages:
            messages = "\n".join(ctx.validation.messages)
            ctx.validation.clear()
            raise AssertionError(f"validation messages while running {self.shader}:\n{messages}")
        start = 0
        for case in self.cases.values():
            case.out = out[start : start + len(case.rows)]
            start += len(case.rows)
        return self.cases
