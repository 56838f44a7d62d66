"""`himalaya view`: show a scene through a pipeline. Without a display, render to a file."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

DEFAULT_OUTPUT = Path("out") / "view.png"


def add_parser(sub: argparse._SubParsersAction) -> None:
    from himalaya.app.render_command import add_scene_render_arguments

    p = sub.add_parser("view", help="show the default (or a chosen) scene and pipeline")
    add_scene_render_arguments(p)
    p.add_argument("--frames", type=int, default=4, help="frames to render before the image")
    p.add_argument("--screenshot", default=str(DEFAULT_OUTPUT),
                   help=f"where the image goes (default {DEFAULT_OUTPUT})")
    p.set_defaults(run=run)


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def run(args: argparse.Namespace) -> int:
    from himalaya.app.image_io import write_image
    from himalaya.app.render_command import open_renderer

    with open_renderer(args) as r:
        image = r.render(max(1, args.frames))
    path = write_image(args.screenshot, image).resolve()
    if has_display():
        print(f"the interactive window is not part of this build yet; rendered headless: {path}")
    else:
        print(f"no display found (DISPLAY is not set): rendered headless instead: {path}")
    return 0
