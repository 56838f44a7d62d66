"""Pass types come from the decorator registry and the `himalaya.passes` entry points."""

from __future__ import annotations

import pytest

from himalaya.graph.pass_api import Pass
from himalaya.graph.registry import REGISTRY, PassRegistry


def test_builtin_passes_load_through_the_entry_point_group():
    names = REGISTRY.names()
    assert {"tonemap", "triangle", "pattern", "blend", "temporal_blend"} <= set(names)
    cls = REGISTRY.get("tonemap")
    assert cls is not None and issubclass(cls, Pass) and cls.type_name == "tonemap"


def test_a_type_name_cannot_be_registered_twice():
    reg = PassRegistry()

    class A(Pass):
        pass

    class B(Pass):
        pass

    reg.register("dup", A)
    with pytest.raises(ValueError, match="registered twice"):
        reg.register("dup", B)


def test_every_builtin_pass_documents_its_params():
    for name in REGISTRY.names():
        cls = REGISTRY.get(name)
        assert cls is not None
        for field, info in cls.Params.model_fields.items():
            assert info.description, f"{name}.{field} has no description"
