"""`himalaya graph`: compile a pipeline without a GPU and print the plan."""

from __future__ import annotations

import argparse

from himalaya.app.options import (
    add_scene_arguments,
    assumed_imports,
    parse_overrides,
    scene_features,
)
from himalaya.graph.compiler import compile_plan
from himalaya.graph.export import to_dot, to_json, to_text
from himalaya.graph.state import CompileOptions


def add_parser(sub: argparse._SubParsersAction) -> None:
    from himalaya.app.cli import parse_set, parse_size

    p = sub.add_parser("graph", help="compile a pipeline file and print the plan (no GPU)")
    p.add_argument("pipeline", help="pipeline YAML file")
    add_scene_arguments(p)
    p.add_argument("--format", choices=("text", "json", "dot"), default="text")
    p.add_argument("--size", type=parse_size, default=(1280, 720), help="viewport WxH")
    p.add_argument("--async-compute", action="store_true",
                   help="plan for a device with an async compute queue")
    p.add_argument("--present", action="store_true", help="the first output is presented")
    p.add_argument("--random-order", type=int, default=None, metavar="SEED",
                   help="passes of one level in a random order drawn from SEED")
    p.add_argument("--set", dest="overrides", type=parse_set, action="append", default=[],
                   metavar="PASS.PARAM=VALUE")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    options = CompileOptions(
        viewport=args.size,
        features=scene_features(args.scene, args.features),
        async_compute=args.async_compute,
        present=args.present,
        random_order_seed=args.random_order,
        overrides=parse_overrides(args.overrides),
        stored=assumed_imports(args.pipeline),
    )
    plan = compile_plan(args.pipeline, options)
    print({"text": to_text, "json": to_json, "dot": to_dot}[args.format](plan))
    return 0
