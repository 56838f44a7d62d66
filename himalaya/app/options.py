"""Turning command-line arguments into compile options shared by the subcommands."""

from __future__ import annotations

import argparse
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from himalaya.app.errors import UsageError
from himalaya.graph.features import FEATURES


def add_scene_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scene", help="a glTF scene (.gltf/.glb) whose features decide the graph")
    p.add_argument(
        "--features",
        default="",
        help=f"comma-separated features to add ({', '.join(FEATURES)})",
    )


def scene_features(scene: str | None, extra: str) -> frozenset[str]:
    found: set[str] = set()
    if scene:
        from himalaya.scene.gltf import load_gltf
        from himalaya.scene.gltf.errors import SceneError

        try:
            found |= load_gltf(Path(scene)).features()
        except SceneError as exc:
            raise UsageError(str(exc)) from None
    for f in (x.strip() for x in extra.split(",")):
        if not f:
            continue
        if f not in FEATURES:
            raise UsageError(f"unknown feature '{f}' (features: {', '.join(FEATURES)})")
        found.add(f)
    return frozenset(found)


def parse_overrides(items: Iterable[tuple[str, str, str]]) -> dict[str, dict[str, object]]:
    """`--set pass.param=value`; values are YAML scalars so types match the file's."""
    from ruamel.yaml import YAML

    yaml = YAML(typ="safe")
    out: dict[str, dict[str, object]] = {}
    for pass_name, param, value in items:
        try:
            parsed = yaml.load(value)
        except Exception as exc:  # ruamel's parse and constructor errors (tags are refused)
            problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
            raise UsageError(f"--set {pass_name}.{param}={value}: not a value ({problem}); "
                             "write a number, true/false, a word or [a, b, c]") from None
        out.setdefault(pass_name, {})[param] = parsed
    return out


def parse_override_list(text: str) -> dict[str, dict[str, object]]:
    """``PASS.PARAM=V,...``: several --set items in one (the measuring tools' variants)."""
    from himalaya.app.cli import parse_set

    return parse_overrides(parse_set(item) for item in text.split(","))


def assumed_imports(pipeline: str | Path) -> dict[str, Any]:
    """Stand-ins for what a pipeline file imports from the persistent store, for
    commands that compile without running anything (graph, bench graph): a 1024x512
    rgba32f image each (the compiler only needs a description). Says so on stderr."""
    import sys

    from himalaya.graph.schema import load_pipeline
    from himalaya.graph.slots import ImageSpec, Size
    from himalaya.graph.state import StoredImage

    names = load_pipeline(pipeline).spec.imports
    if names:
        print(f"note: {', '.join(names)} (imported from the persistent store) assumed "
              "rgba32f 1024x512", file=sys.stderr)
    return {n: StoredImage(ImageSpec("rgba32f", Size.absolute(1024, 512)), "assumed")
            for n in names}
