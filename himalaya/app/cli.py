"""The `himalaya` command line: a thin layer over the Python API."""

from __future__ import annotations

import argparse
import logging
import sys

from himalaya.app.errors import UsageError
from himalaya.graph.errors import GraphError


def parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"size must look like 1280x720, not '{text}'") from None
    if not (0 < w <= 16384 and 0 < h <= 16384):
        raise argparse.ArgumentTypeError(f"size {w}x{h} is out of range (1..16384)")
    return (w, h)


def parse_set(text: str) -> tuple[str, str, str]:
    if "=" not in text or "." not in text.split("=", 1)[0]:
        raise argparse.ArgumentTypeError(f"--set takes pass.param=value, not '{text}'")
    key, value = text.split("=", 1)
    pass_name, param = key.split(".", 1)
    return (pass_name, param, value)


def build_parser() -> argparse.ArgumentParser:
    from himalaya.app import (
        bake_command,
        bench_command,
        graph_command,
        render_command,
        view_command,
    )
    from himalaya.app.parity import command as parity_command

    parser = argparse.ArgumentParser(prog="himalaya", description=__doc__)
    parser.add_argument("-v", "--verbose", action="store_true", help="log at INFO level")
    parser.add_argument("--version", action=_Version, nargs=0,
                        help="print the version and the Vulkan device and driver, and exit")
    sub = parser.add_subparsers(dest="command", required=True)
    graph_command.add_parser(sub)
    render_command.add_parser(sub)
    bench_command.add_parser(sub)
    view_command.add_parser(sub)
    parity_command.add_parser(sub)
    bake_command.add_parser(sub)
    return parser


def version_text() -> str:
    """The package's version (pyproject.toml's, as installed) and the Vulkan device and
    driver this machine renders with."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        ours = version("himalaya")
    except PackageNotFoundError:  # run from a checkout without installing it
        ours = "unknown (not installed)"
    lines = [f"himalaya {ours}"]
    try:
        from himalaya.rhi.context import Context

        ctx = Context.create(validation=False)
    except Exception as exc:  # no loader, no device: say so, the version still prints
        lines.append(f"Vulkan: not available ({exc})")
        return "\n".join(lines)
    try:
        c = ctx.caps
        lines.append(f"Vulkan {c.api_version}: {c.device_name} ({c.device_type}), driver "
                     f"{c.driver_name} {c.driver_info}".rstrip())
        lines.append(f"ray tracing: {'yes' if c.ray_tracing else 'no'}")
    finally:
        ctx.destroy()
    return "\n".join(lines)


class _Version(argparse.Action):
    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: object, option_string: str | None = None) -> None:
        print(version_text())
        parser.exit()


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    from himalaya.rhi.shaders import ShaderCompileError

    try:
        return int(args.run(args) or 0)
    except (GraphError, UsageError, ShaderCompileError) as exc:
        print(f"himalaya: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
