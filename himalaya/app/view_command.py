"""`himalaya view`: show a pipeline's frame. Without a display, render it to a file."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

DEFAULT_PIPELINE = Path(__file__).resolve().parents[2] / "pipelines" / "examples" / "triangle.yaml"
DEFAULT_OUTPUT = Path("out") / "view.png"


def add_parser(sub: argparse._SubParsersAction) -> None:
    from himalaya.app.cli import parse_size

    p = sub.add_parser("view", help="show the default (or a chosen) pipeline's frame")
    p.add_argument("--pipeline", default=str(DEFAULT_PIPELINE), help="pipeline YAML file")
    p.add_argument("--size", type=parse_size, default=(1280, 720), help="WxH")
    p.add_argument("--frames", type=int, default=8, help="frames to render before the image")
    p.add_argument("--screenshot", default=str(DEFAULT_OUTPUT),
                   help=f"where the image goes (default {DEFAULT_OUTPUT})")
    p.set_defaults(run=run)


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def run(args: argparse.Namespace) -> int:
    from himalaya.app.headless import render_pipeline
    from himalaya.app.image_io import write_image

    image = render_pipeline(args.pipeline, size=args.size, frames=max(1, args.frames))
    path = write_image(args.screenshot, image).resolve()
    if has_display():
        print(f"the interactive window is not part of this build yet; rendered headless: {path}")
    else:
        print(f"no display found (DISPLAY is not set): rendered headless instead: {path}")
    return 0
