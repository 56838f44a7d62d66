"""`himalaya view`: show a scene through a pipeline in a window. Without a display it
says so and renders the image headless instead, naming the file."""

from __future__ import annotations

import argparse
from pathlib import Path

from himalaya.app.viewer.window import has_display

DEFAULT_OUTPUT = Path("out") / "view.png"
HEADLESS_FRAMES = 4


def add_parser(sub: argparse._SubParsersAction) -> None:
    from himalaya.app.render_command import add_scene_render_arguments

    p = sub.add_parser("view", help="show the default (or a chosen) scene and pipeline")
    add_scene_render_arguments(p)
    p.add_argument("--frames", type=int, default=None,
                   help="render this many frames, write --screenshot and exit "
                        f"(default: until the window closes; headless: {HEADLESS_FRAMES})")
    p.add_argument("--screenshot", default=None,
                   help="with --frames: where the last frame goes (default "
                        f"{DEFAULT_OUTPUT}); without: where F12 writes")
    p.add_argument("--no-vsync", dest="vsync", action="store_false",
                   help="present without waiting for the display's refresh")
    p.add_argument("--no-watch", dest="watch", action="store_false",
                   help="do not reload pipeline files and shaders when they change")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from himalaya.app.errors import UsageError

    if args.frames is not None and args.frames < 1:
        raise UsageError("--frames must be at least 1")
    if not has_display():
        return _headless(args, "no display found (DISPLAY is not set)")
    from himalaya.app.viewer.window import NoDisplayError

    try:
        return _interactive(args)
    except NoDisplayError as exc:
        return _headless(args, str(exc))


def _interactive(args: argparse.Namespace) -> int:
    from himalaya.app.options import parse_overrides
    from himalaya.app.viewer.app import Viewer, ViewerOptions

    options = ViewerOptions(
        scene=args.scene, pipeline=args.pipeline,
        env=None if args.env == "none" else args.env, size=args.size, camera=args.camera,
        overrides=parse_overrides(args.overrides), vsync=args.vsync, watch=args.watch,
        bake=args.bake)
    screenshot = args.screenshot
    if args.frames is not None and screenshot is None:
        screenshot = str(DEFAULT_OUTPUT)
    with Viewer(options) as viewer:
        written = viewer.run(args.frames, screenshot)
    if written is not None:
        print(f"wrote {written} ({viewer.frames} frame(s))")
    elif args.frames is not None:
        print(f"the window closed after {viewer.frames} of {args.frames} frames: "
              "no screenshot written")
    return 0


def _headless(args: argparse.Namespace, why: str) -> int:
    from himalaya.app.image_io import write_image
    from himalaya.app.render_command import open_renderer

    frames = args.frames or HEADLESS_FRAMES
    with open_renderer(args) as r:
        image = r.render(frames)
    path = write_image(args.screenshot or DEFAULT_OUTPUT, image).resolve()
    print(f"{why}: rendered headless instead ({frames} frames): {path}")
    return 0
