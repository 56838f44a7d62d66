"""A pass with internal scratch, rendered: the graph creates the image, the pass orders
its own two dispatches (compute_barrier), and synchronization validation stays silent
across frames."""

from __future__ import annotations

import struct
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pytest

from himalaya.graph.pass_api import Pass, PassParams
from himalaya.graph.recording import PassRecording, PassSetup
from himalaya.graph.registry import register_pass
from himalaya.graph.schema import parse_pipeline
from himalaya.graph.slots import ImageSpec, Slot, Usage, internal, sampled, storage_write
from himalaya.graph.state import CompileOptions

pytestmark = pytest.mark.gpu


@register_pass("test_two_step")
class TwoStep(Pass):
    """Test-only: out = 2 * src, through an internal scratch image."""

    kind = "compute"

    @classmethod
    def declare(cls, params: PassParams, settings: Mapping[str, Any]) -> Sequence[Slot]:
        return [sampled("src"), internal("scratch", Usage.STORAGE_READ_WRITE,
                                         ImageSpec("rgba16f")),
                storage_write("out", ImageSpec("rgba16f"))]

    def setup(self, setup: PassSetup) -> None:
        self.pipeline = setup.compute("tests/two_step.comp", push_constant_size=4)

    def record(self, rec: PassRecording) -> None:
        rec.bind(self.pipeline)
        for step in (0, 1):
            if step:
                rec.compute_barrier()
            rec.push_constants(self.pipeline, struct.pack("<I", step))
            rec.dispatch_image("out")


PIPELINE = """
pipeline: two_step
passes:
  source:
    type: pattern
    params: {kind: gradient, color_a: [0, 0, 0, 1], color_b: [0.5, 0.25, 0, 1]}
    writes: {out: pattern}
  twice: {type: test_two_step, reads: {src: pattern}, writes: {out: doubled}}
outputs: [doubled]
"""


def test_internal_scratch_on_the_gpu(vk_ctx):
    from himalaya.graph.executor import Executor

    with Executor(vk_ctx, parse_pipeline(PIPELINE, "two_step.yaml"),
                  CompileOptions(viewport=(32, 16))) as ex:
        assert ex.plan.resource("twice:scratch").lifetime == "managed"
        ex.render(3)
        pattern = ex.readback("pattern")
        doubled = ex.readback("doubled")
    np.testing.assert_allclose(doubled, 2 * pattern, rtol=1e-3)
    assert doubled[..., 0].max() > 0.9
