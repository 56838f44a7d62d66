"""The mip-chain passes' declarations (downsample, upsample) and the example pipeline that
uses them, compiled without a GPU."""

from __future__ import annotations

from pathlib import Path

from himalaya.graph.compiler import compile_plan
from himalaya.graph.registry import REGISTRY
from himalaya.graph.schema import load_pipeline
from himalaya.graph.slots import Usage
from himalaya.graph.state import CompileOptions

EXAMPLE = Path(__file__).resolve().parents[2] / "pipelines" / "examples" / "mip_chain.yaml"


def _slots(type_name: str) -> dict:
    cls = REGISTRY.get(type_name)
    assert cls is not None and cls.kind == "compute"
    return {s.name: s for s in cls.declare(cls.Params(), {})}


def test_downsample_declaration():
    slots = _slots("downsample")
    assert slots["src"].usage is Usage.SAMPLED and slots["src"].sampler == "linear_clamp"
    dst = slots["dst"]
    assert dst.usage is Usage.STORAGE_WRITE and dst.image is not None
    assert dst.image.format == "rgba16f" and dst.image.size.scale == 0.5
    assert REGISTRY.get("downsample").Params().karis is False


def test_upsample_declaration_reads_and_writes_dst_in_place():
    slots = _slots("upsample")
    assert slots["src"].usage is Usage.SAMPLED
    assert slots["dst"].usage is Usage.STORAGE_READ_WRITE and slots["dst"].image is None
    p = REGISTRY.get("upsample").Params()
    assert (p.radius, p.weight, p.keep) == (1.0, 1.0, 1.0)
    units = REGISTRY.get("upsample").Params.model_fields["radius"].json_schema_extra
    assert units == {"unit": "source texels"}


def test_mip_chain_example_is_one_image_of_six_mips():
    plan = compile_plan(load_pipeline(EXAMPLE), CompileOptions(viewport=(256, 128)))
    chain = plan.resource("chain")
    assert (chain.width, chain.height, chain.mips, chain.lifetime) == (128, 64, 6, "managed")
    assert len(plan.levels) == 14  # every level waits for the one above or below it
    assert all(b.mips is not None and b.mips[1] == 1
               for b in plan.barriers if b.resource == "chain")
