"""Malformed inputs for the command line: pipeline files, arguments, glTF and .hdr files.

    python tools/fuzz_inputs.py OUT_DIR [--seed N] [--count N]

Every case is a folder under OUT_DIR holding its input files and a ``case.json``:

    {"name": ..., "class": "yaml.alias", "argv": ["graph", "pipeline.yaml"],
     "expect": "error" | "any", "mentions": "pipeline.yaml" | null,
     "render_argv": [...] | null, "detail": "what a random mutation changed"}

``argv`` is the command line to run from inside the folder. ``expect`` is "error" when
the input is invalid for certain (the CLI must exit 2), "any" when it may be valid (exit
0 or 2). ``mentions`` is the file an exit-2 message must name. ``render_argv``, on a
seeded sample of the cases, renders the same input at 32x32 into ``out.exr``. To
reproduce one: ``cd OUT_DIR/NNN-class && himalaya ARGV...``.

Cases are mutations of the shipped pipelines (``pipelines/``), of small shipped glTF
files (``$HIMALAYA_ASSETS``, default ``../shared/assets``) and of a small panorama made
from a shipped .hdr; without the assets, generated stand-ins take their place. There are
targeted cases, one class of hostile input each (``TARGETED_CLASSES``), and ``--count``
random ones (byte flips, truncations, line deletions and duplications, values swapped
for values of the wrong type or range). The same seed gives the same cases.
``generate_cases`` returns them in memory; ``write_cases`` writes them.
"""

from __future__ import annotations

import argparse
import io
import json
import math
import os
import random
import re
import struct
import sys
import zlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

REPO = Path(__file__).resolve().parents[1]
PIPELINES = REPO / "pipelines"
Expect = Literal["error", "any"]

DEFAULT_SEED = 16
DEFAULT_COUNT = 90
RENDER_SAMPLE = 10
RENDER_SIZE = "32x32"


@dataclass
class Case:
    name: str
    kind: str  # the class of input it exercises, e.g. "yaml.alias"
    argv: tuple[str, ...]
    files: dict[str, bytes] = field(default_factory=dict)
    # symbolic links to make in the folder (name -> target), for URIs that reach out
    links: dict[str, str] = field(default_factory=dict)
    folders: tuple[str, ...] = ()
    fifos: tuple[str, ...] = ()  # named pipes: opening one for reading blocks for ever
    expect: Expect = "error"
    mentions: str | None = None
    render_argv: tuple[str, ...] | None = None
    detail: str = ""  # what a random mutation changed, to reproduce a failure by eye
    renderable: bool = True  # False: valid, but too large to render in a quick test

    @property
    def command(self) -> str:
        return self.argv[0]

    def manifest(self) -> dict[str, Any]:
        return {"name": self.name, "class": self.kind, "argv": list(self.argv),
                "expect": self.expect, "mentions": self.mentions,
                "render_argv": list(self.render_argv) if self.render_argv else None,
                "detail": self.detail}

    def write(self, folder: Path) -> Path:
        folder.mkdir(parents=True, exist_ok=True)
        for sub in self.folders:
            (folder / sub).mkdir(parents=True, exist_ok=True)
        for rel, data in self.files.items():
            path = folder / rel
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(data)
        for rel in self.fifos:
            if not (folder / rel).exists():
                os.mkfifo(folder / rel)
        for rel, target in self.links.items():
            link = folder / rel
            if link.is_symlink() or link.exists():
                link.unlink()
            os.symlink(target, link)
        (folder / "case.json").write_text(json.dumps(self.manifest(), indent=2) + "\n")
        return folder


# -- sources: shipped pipelines, small glTF scenes, a small panorama ---------------------


def assets_root() -> Path:
    return Path(os.environ.get("HIMALAYA_ASSETS", REPO.parent / "shared" / "assets"))


def shipped_pipelines() -> dict[str, str]:
    """Every shipped pipeline file by name (bench_25 adds nothing the others lack)."""
    files = sorted(PIPELINES.glob("*.yaml")) + sorted((PIPELINES / "examples").glob("*.yaml"))
    return {p.stem: p.read_text() for p in files if p.stem != "bench_25"}


def tiny_png(width: int = 4, height: int = 4, rgba: tuple[int, ...] = (200, 120, 40, 255)
             ) -> bytes:
    """A valid PNG written by hand (zlib, CRCs), so the generator needs no imaging library."""
    channels = len(rgba)
    row = b"\0" + bytes(rgba) * width
    color_type = {3: 2, 4: 6}[channels]
    ihdr = struct.pack(">IIBBBBB", width, height, 8, color_type, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + _png_chunk(b"IHDR", ihdr)
            + _png_chunk(b"IDAT", zlib.compress(row * height)) + _png_chunk(b"IEND", b""))


def _png_chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(
        ">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def png_claiming(width: int, height: int) -> bytes:
    """A PNG whose header claims ``width`` x ``height`` over a few bytes of pixel data."""
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + _png_chunk(b"IHDR", ihdr)
            + _png_chunk(b"IDAT", zlib.compress(b"\0" * 64)) + _png_chunk(b"IEND", b""))


@dataclass
class Scene:
    """A glTF document with its external files; ``main`` is the .gltf file's name."""

    doc: dict[str, Any]
    files: dict[str, bytes]
    main: str = "scene.gltf"

    def copy(self) -> Scene:
        return Scene(json.loads(json.dumps(self.doc)), dict(self.files), self.main)

    def encoded(self) -> dict[str, bytes]:
        return {self.main: dump_json(self.doc, indent=1), **self.files}


def huge_int(digits: int) -> str:
    """A stand-in that ``dump_json`` writes as an integer of ``digits`` nines: Python
    itself cannot turn one of more than 4300 digits into text."""
    return f"<int:{digits}>"


def dump_json(doc: Any, indent: int | None = None) -> bytes:
    text = json.dumps(doc, indent=indent)
    return re.sub(r'"<int:(\d+)>"', lambda m: "9" * int(m.group(1)), text).encode()


def quad_scene() -> Scene:
    """A textured quad with a camera, a sun and a point light: every loader path is on."""
    positions = struct.pack("<12f", 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0)
    normals = struct.pack("<12f", *([0, 0, 1] * 4))
    uvs = struct.pack("<8f", 0, 1, 1, 1, 1, 0, 0, 0)
    indices = struct.pack("<6H", 0, 1, 2, 0, 2, 3) + b"\0\0"
    blob = positions + normals + uvs + indices
    views, offset = [], 0
    for part in (positions, normals, uvs, indices):
        views.append({"buffer": 0, "byteOffset": offset, "byteLength": len(part)})
        offset += len(part)
    views[3]["byteLength"] = 12
    doc: dict[str, Any] = {
        "asset": {"version": "2.0", "generator": "tools/fuzz_inputs.py"},
        "extensionsUsed": ["KHR_lights_punctual", "KHR_materials_emissive_strength"],
        "scene": 0,
        "scenes": [{"nodes": [0, 1, 2, 3]}],
        "nodes": [
            {"mesh": 0, "name": "quad"},
            {"camera": 0, "translation": [0.5, 0.5, 3.0]},
            {"extensions": {"KHR_lights_punctual": {"light": 0}},
             "rotation": [-0.38, 0.0, 0.0, 0.92]},
            {"extensions": {"KHR_lights_punctual": {"light": 1}}, "translation": [0.5, 0.5, 1]},
        ],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1,
                                                   "TEXCOORD_0": 2},
                                    "indices": 3, "material": 0}]}],
        "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0},
                                                "metallicFactor": 0.0},
                       "emissiveFactor": [0.1, 0.1, 0.1],
                       "extensions": {"KHR_materials_emissive_strength":
                                      {"emissiveStrength": 2.0}}}],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{"magFilter": 9729, "minFilter": 9987}],
        "images": [{"uri": "base.png"}],
        "cameras": [{"type": "perspective",
                     "perspective": {"yfov": 0.8, "znear": 0.05, "zfar": 100}}],
        "extensions": {"KHR_lights_punctual": {"lights": [
            {"type": "directional", "intensity": 3.0, "color": [1, 1, 1]},
            {"type": "point", "intensity": 5.0, "range": 10.0},
        ]}},
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
             "min": [0, 0, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC2"},
            {"bufferView": 3, "componentType": 5123, "count": 6, "type": "SCALAR"},
        ],
        "bufferViews": views,
        "buffers": [{"uri": "scene.bin", "byteLength": len(blob)}],
    }
    return Scene(doc, {"scene.bin": blob, "base.png": tiny_png()})


def shipped_scenes() -> list[Scene]:
    """Small shipped .gltf files with their buffers; their images, which are most of
    their bytes, become tiny PNGs of the same names."""
    out = [quad_scene()]
    gltf = assets_root() / "gltf"
    for model in ("TwoSidedPlane", "TextureTransformTest"):
        path = gltf / model / f"{model}.gltf"
        if not path.is_file():
            continue
        doc = json.loads(path.read_text())
        files: dict[str, bytes] = {}
        for buffer in doc.get("buffers", []):
            files[buffer["uri"]] = (path.parent / buffer["uri"]).read_bytes()
        for image in doc.get("images", []):
            if "uri" in image:
                files[image["uri"]] = tiny_png()
        out.append(Scene(doc, files, f"{model}.gltf"))
    return out


def glb_bytes(doc: dict[str, Any], blob: bytes, *, version: int = 2,
              json_type: bytes = b"JSON", bin_type: bytes = b"BIN\0") -> bytes:
    doc = json.loads(json.dumps(doc))
    doc["buffers"] = [{"byteLength": len(blob)}]
    for image in doc.get("images", []):
        image.pop("uri", None)
        image.update({"bufferView": len(doc["bufferViews"]), "mimeType": "image/png"})
    png = tiny_png()
    doc["bufferViews"].append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(png)})
    blob = blob + png
    doc["buffers"][0]["byteLength"] = len(blob)
    text = dump_json(doc)
    text += b" " * (-len(text) % 4)
    blob += b"\0" * (-len(blob) % 4)
    chunks = struct.pack("<I4s", len(text), json_type) + text
    chunks += struct.pack("<I4s", len(blob), bin_type) + blob
    return struct.pack("<4sII", b"glTF", version, 12 + len(chunks)) + chunks


def quad_glb(**kwargs: Any) -> bytes:
    scene = quad_scene()
    return glb_bytes(scene.doc, scene.files["scene.bin"], **kwargs)


def hdr_bytes(pixels: list[list[tuple[float, float, float]]] | None = None, *,
              width: int = 16, height: int = 8, header: bytes | None = None,
              resolution: bytes | None = None) -> bytes:
    """A flat (not run-length encoded) Radiance RGBE file."""
    head = header or b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n"
    rows = pixels if pixels is not None else _sky_pixels(width, height)
    height, width = len(rows), len(rows[0]) if rows else 0
    body = b"".join(_rgbe(*p) for row in rows for p in row)
    res = resolution if resolution is not None else b"-Y %d +X %d" % (height, width)
    return head + res + b"\n" + body


def _rgbe(r: float, g: float, b: float) -> bytes:
    m = max(r, g, b)
    if m < 1e-32:
        return b"\0\0\0\0"
    mantissa, exponent = math.frexp(m)
    scale = mantissa * 256.0 / m
    return bytes((int(r * scale), int(g * scale), int(b * scale), exponent + 128))


def _sky_pixels(width: int, height: int) -> list[list[tuple[float, float, float]]]:
    """A gradient panorama: bright zenith, a sun spot, a darker ground."""
    rows = []
    for y in range(height):
        up = 1.0 - (y + 0.5) / height
        row = [(0.3 + up, 0.5 + up, 0.9 + up) if up > 0.5 else (0.2, 0.15, 0.1)
               for _ in range(width)]
        if y == height // 4:
            row[width // 3] = (50.0, 45.0, 40.0)
        rows.append(row)
    return rows


def shipped_panorama(width: int = 16, height: int = 8) -> bytes:
    """A shipped HDRI scaled down to ``width`` x ``height``, with its own header lines."""
    path = assets_root() / "hdri" / "studio_small_03_1k.hdr"
    try:
        import cv2
        import numpy as np
    except ImportError:
        return hdr_bytes(width=width, height=height)
    if not path.is_file():
        return hdr_bytes(width=width, height=height)
    image = cv2.imread(str(path), cv2.IMREAD_ANYDEPTH | cv2.IMREAD_COLOR)
    if image is None:
        return hdr_bytes(width=width, height=height)
    small = cv2.resize(image, (width, height), interpolation=cv2.INTER_AREA)[..., ::-1]
    small = np.clip(np.nan_to_num(small), 0.0, 65504.0)
    raw = path.read_bytes()[:4096]
    header = raw[: raw.index(b"\n\n") + 2] if b"\n\n" in raw else None
    rows = [[(float(p[0]), float(p[1]), float(p[2])) for p in row] for row in small]
    return hdr_bytes(rows, header=header)


# -- mutations -----------------------------------------------------------------------------

# Values of the wrong type or far out of range, swapped in for whatever a field held.
WRONG_VALUES: tuple[Any, ...] = (
    "abc", "", -1, 0, 1, 2.5, 3, 9, 65535, 100000, 2**31, 2**63, 1e308, -1e308,
    float("inf"), float("-inf"), float("nan"), 1e-300, True, False, None, [], [1, 2],
    [float("nan"), 0.0, 0.0], [1e308, 1e308, 1e308], {"a": 1}, {}, "settings.msaa",
    "{m}", "viewport", "full", "hdr.history", "ldr@mip99", "x" * 300, "../../etc/passwd",
)
# Text a user may type after --set pass.param=
SET_VALUES: tuple[str, ...] = (
    "abc", "''", "-1", "0", "2.5", "9", "1e308", "-1e308", ".inf", "-.inf", ".nan",
    "[.nan, 0, 0]", "[1e308, 0, 0, 1]", "[1, 2", "{a: b", "!!python/object:os.system x",
    "!!binary AAAA", "!!float abc", "&a 1", "*a", "true", "null", "[]", "{}",
    "99999999999999999999", "0x10", "1_000", "~", "'\\x00'", "- a", "? a",
)
SIZES: tuple[str, ...] = ("0x0", "-4x4", "16384x16384x1", "abc", "32", "1x99999", "x", "")


def _paths(value: Any, prefix: tuple[Any, ...] = ()) -> Iterator[tuple[Any, ...]]:
    """Every key path of a JSON-like value, inner ones included."""
    if isinstance(value, dict):
        for k, v in value.items():
            yield (*prefix, k)
            yield from _paths(v, (*prefix, k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield (*prefix, i)
            yield from _paths(v, (*prefix, i))


def _set_path(root: Any, path: tuple[Any, ...], value: Any) -> None:
    for part in path[:-1]:
        root = root[part]
    root[path[-1]] = value


def _del_path(root: Any, path: tuple[Any, ...]) -> None:
    for part in path[:-1]:
        root = root[part]
    del root[path[-1]]


def _wrong(rng: random.Random) -> Any:
    value = rng.choice(WRONG_VALUES)
    return json.loads(json.dumps(value)) if isinstance(value, list | dict) else value


def flip_bytes(data: bytes, rng: random.Random, count: int = 3,
               span: tuple[int, int] | None = None) -> bytes:
    out = bytearray(data)
    lo, hi = span or (0, len(out))
    for _ in range(count):
        if hi > lo:
            i = rng.randrange(lo, hi)
            out[i] ^= 1 << rng.randrange(8)
    return bytes(out)


def _yaml_text(data: Any) -> str:
    from ruamel.yaml import YAML

    yaml = YAML(typ="rt")
    yaml.width = 4096
    buf = io.StringIO()
    yaml.dump(data, buf)
    return buf.getvalue()


def _yaml_round_trip(text: str) -> Any:
    from ruamel.yaml import YAML

    return YAML(typ="rt").load(text)


def mutate_yaml_value(text: str, rng: random.Random) -> tuple[str, str]:
    """Swap one value (or key) of the file for one of the wrong type; comments stay."""
    data = _yaml_round_trip(text)
    paths = list(_paths(data))
    path = rng.choice(paths)
    action = rng.random()
    if action < 0.7:
        value = _wrong(rng)
        _set_path(data, path, value)
        what = f"{'.'.join(map(str, path))}={value!r}"[:120]
    elif action < 0.85:
        _del_path(data, path)
        what = f"del {'.'.join(map(str, path))}"
    else:
        parent: Any = data
        for part in path[:-1]:
            parent = parent[part]
        new = rng.choice(["x", "type", "when", "params", "zz_unknown", "1", "passes"])
        if isinstance(parent, dict):
            parent[new] = parent.pop(path[-1])
        else:
            parent.insert(path[-1], new)
        what = f"rename or insert at {'.'.join(map(str, path))}: {new}"
    return _yaml_text(data), what


def mutate_lines(text: str, rng: random.Random) -> tuple[str, str]:
    lines = text.splitlines(keepends=True)
    if not lines:
        return text, "empty"
    op = rng.choice(("delete", "duplicate", "swap", "indent", "truncate"))
    i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
    if op == "delete":
        del lines[i: i + rng.randint(1, 3)]
    elif op == "duplicate":
        lines.insert(j, lines[i])
    elif op == "swap":
        lines[i], lines[j] = lines[j], lines[i]
    elif op == "indent":
        lines[i] = " " * rng.choice((1, 2, 3, 8)) + lines[i]
    else:
        return text[: rng.randrange(len(text))], "truncate"
    return "".join(lines), op


def mutate_json_doc(doc: dict[str, Any], rng: random.Random) -> str:
    """Swap, delete or duplicate one element of a glTF document; returns what changed."""
    paths = [p for p in _paths(doc) if p[0] != "asset" or rng.random() < 0.1]
    path = rng.choice(paths)
    action = rng.random()
    if action < 0.75:
        value = _wrong(rng)
        _set_path(doc, path, value)
        return f"{'/'.join(map(str, path))}={value!r}"[:120]
    if action < 0.9:
        _del_path(doc, path)
        return f"del {'/'.join(map(str, path))}"
    parent: Any = doc
    for part in path[:-1]:
        parent = parent[part]
    if isinstance(parent, list):
        parent.append(json.loads(json.dumps(parent[path[-1]])))
    return f"dup {'/'.join(map(str, path))}"


# -- targeted cases: one class of hostile input each -----------------------------------------

_BOMB = """a: &a ["x", "x", "x", "x", "x", "x", "x", "x", "x"]
b: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a]
c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b]
d: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c]
e: &e [*d, *d, *d, *d, *d, *d, *d, *d, *d]
f: &f [*e, *e, *e, *e, *e, *e, *e, *e, *e]
g: &g [*f, *f, *f, *f, *f, *f, *f, *f, *f]
"""


def _graph(pipeline: str = "pipeline.yaml", *extra: str) -> tuple[str, ...]:
    return ("graph", pipeline, *extra)


def _render(*extra: str, output: str = "out.exr") -> tuple[str, ...]:
    return ("render", *extra, "--size", RENDER_SIZE, "--output", output)


class _Targets:
    """Builds the targeted cases; each method adds the cases of one group of classes."""

    def __init__(self, pipelines: dict[str, str], panorama: bytes) -> None:
        self.p = pipelines
        self.panorama = panorama
        self.cases: list[Case] = []

    def add(self, kind: str, argv: tuple[str, ...], files: dict[str, bytes] | None = None,
            **kw: Any) -> None:
        self.cases.append(Case("", kind, argv, files or {}, **kw))

    def pipeline(self, kind: str, text: str | bytes, *extra: str, expect: Expect = "error",
                 name: str = "pipeline.yaml", renderable: bool = True) -> None:
        data = text.encode() if isinstance(text, str) else text
        self.add(kind, _graph(name, *extra), {name: data}, expect=expect, mentions=name,
                 renderable=renderable)

    def edit(self, base: str, old: str, new: str) -> str:
        text = self.p[base]
        if old not in text:
            raise ValueError(f"{base}.yaml no longer holds {old!r}: update the fuzz target")
        return text.replace(old, new, 1)

    # pipeline files: bytes and size
    def pipeline_bytes(self) -> None:
        raster = self.p["raster"]
        self.pipeline("yaml.non_utf8", raster.encode().replace(b"# The real", b"# caf\xe9 real"))
        self.pipeline("yaml.non_utf8", b"\xff\xfe" + "pipeline: x\n".encode("utf-16-le"))
        self.pipeline("yaml.nul", raster.replace("passes:", "passes:\0", 1))
        self.pipeline("yaml.huge_file", raster + "#" * (1 << 20) + "\n")
        many = "\n".join(f"  p{i}: {{type: pattern, writes: {{out: x{i}}}}}" for i in range(1100))
        self.pipeline("yaml.too_many_passes", f"pipeline: many\npasses:\n{many}\noutputs: [x0]\n")
        most = "\n".join(f"  p{i}: {{type: pattern, writes: {{out: x{i}}}}}" for i in range(1024))
        self.pipeline("yaml.many_passes", f"pipeline: most\npasses:\n{most}\noutputs: [x0]\n",
                      expect="any")
        self.pipeline("yaml.empty", "")
        self.pipeline("yaml.not_a_mapping", "- just\n- a list\n")
        self.pipeline("yaml.huge_int", self.edit("persistent", "settings: {variant: 1}",
                                                 f"settings: {{variant: {'9' * 5000}}}"))
        self.pipeline("yaml.syntax", "pipeline: x\npasses: [\n")
        self.pipeline("yaml.tab_indent", "pipeline: x\npasses:\n\ta: {type: pattern}\n")
        self.pipeline("yaml.duplicate_key", self.p["fan_in"] + "pipeline: again\n")
        self.pipeline("yaml.python_tag", self.edit(
            "fan_in", "pipeline: fan_in", "pipeline: !!python/object/apply:os.system [ls]"))
        # tags that construct something other than text: refused or taken as text
        for tagged in ("!!binary AAAA", "!!timestamp 2001-12-14", "!!set {a, b}",
                       "!!omap [a: 1]", "!custom x", "!!int '3'"):
            self.pipeline("yaml.tag", self.edit("fan_in", "pipeline: fan_in",
                                                f"pipeline: {tagged}"), expect="any")
        self.pipeline("yaml.tag", self.edit("fan_in", "cell: 4", "cell: !!timestamp 2001-12-14"))
        self.pipeline("yaml.tag", self.edit("fan_in", "weight_a: 1.0", "weight_a: !!binary AAAA"))
        self.add("yaml.missing_file", _graph("nosuch.yaml"), mentions="nosuch.yaml")
        self.add("yaml.folder", _graph("folder.yaml"), folders=("folder.yaml",),
                 mentions="folder.yaml")
        self.add("yaml.device", _graph("zero.yaml"), links={"zero.yaml": "/dev/zero"},
                 mentions="zero.yaml")
        self.add("yaml.device", _graph("fifo.yaml"), fifos=("fifo.yaml",), mentions="fifo.yaml")

    # pipeline files: nesting and aliases
    def pipeline_nesting(self) -> None:
        deep = "[" * 5000 + "]" * 5000
        self.pipeline("yaml.deep_flow", f"pipeline: deep\nsettings: {{x: {deep}}}\n")
        self.pipeline("yaml.deep_flow", "{" * 3000 + "}" * 3000)
        self.pipeline("yaml.deep_json", '{"pipeline": "deep", "settings": {"x": '
                      + "[" * 2000 + "]" * 2000 + "}}", name="pipeline.json")
        block = "".join(" " * i + f"k{i}:\n" for i in range(400))
        self.pipeline("yaml.deep_block", f"pipeline: deep\nsettings:\n{block}")
        self.pipeline("yaml.deep_block", "pipeline: deep\nsettings:\n  x: " + "- " * 3000 + "x\n")
        self.pipeline("yaml.billion_laughs", _BOMB + self.p["fan_in"])
        self.pipeline("yaml.billion_laughs", self.edit(
            "fan_in", "params: {weight_a: 1.0, weight_b: 1.0}",
            "params: &w {weight_a: 1.0, weight_b: 1.0}").replace(
            "params: {operator: clamp, metered: false}", "params: *w"))
        self.pipeline("yaml.merge_key", self.edit(
            "fan_in", "params: {weight_a: 1.0, weight_b: 1.0}",
            "params: &w {weight_a: 1.0, weight_b: 1.0}\n    extra: {<<: *w}"))
        self.pipeline("yaml.merge_key", self.edit(
            "fan_in", "params: {weight_a: 1.0, weight_b: 1.0}",
            "params: {<<: {weight_a: 1.0}, weight_b: 1.0}"))

    # when: expressions
    def when(self) -> None:
        whens: tuple[tuple[str, Expect], ...] = (
            ("settings.msaa > 'abc'", "error"), ("settings.msaa + 1", "error"),
            ("alpha_mask < 3", "any"), ("1and alpha_mask", "error"),
            ("__import__('os')", "error"), ("settings.msaa.real", "error"),
            ("not " * 20000 + "alpha_mask", "error"),
            ("(" * 150 + "alpha_mask" + ")" * 150, "any"),
            ("(" * 400 + "alpha_mask" + ")" * 400, "any"),
            ("not " * 240 + "alpha_mask", "any"),
            ("settings.nosuch", "any"), ("nosuch_feature", "error"), ("", "any"),
        )
        for when, expect in whens:
            kind = "when.deep" if len(when) > 100 else "when.type_error"
            self.pipeline(kind, self.edit("raster", "when: alpha_mask",
                                          f"when: {json.dumps(when)}"), expect=expect)
        for value in ("5", "[a]", "{a: 1}", "true"):
            self.pipeline("when.type_error", self.edit("raster", "when: alpha_mask",
                                                        f"when: {value}"))
        self.pipeline("when.type_error", self.edit(
            "raster", "type: gpu_cull", 'type: gpu_cull\n    when: "settings.msaa == \'4\'"'),
            expect="any")

    # settings out of range or of the wrong type
    def settings(self) -> None:
        msaa: tuple[tuple[str, Expect], ...] = (
            ("2.5", "error"), ("3", "error"), ("'4'", "error"), ("0", "error"), ("16", "error"),
            ("-4", "error"), ("true", "error"), ("[4]", "error"), (".nan", "error"),
            ("8", "any"))
        for value, expect in msaa:
            self.pipeline("settings.msaa", self.edit("raster", "msaa: 4", f"msaa: {value}"),
                          expect=expect)
        for value in ("9", "0", "-1", "2.5", "1e308", "'4'"):
            self.pipeline("settings.shadow_cascades",
                          self.edit("raster", "shadow_cascades: 4", f"shadow_cascades: {value}"))
        for name, value in (("aliasing", "'yes'"), ("aliasing", "'no'"), ("jitter", "2"),
                            ("async_compute", "[]"), ("scene_draws", "-1")):
            self.pipeline("settings.type", self.edit(
                "raster", "  shadow_cascades: 4", f"  shadow_cascades: 4\n  {name}: {value}"))
        self.pipeline("settings.type", self.edit("raster", "  msaa: 4", "  msaa: {a: 1}"))
        self.pipeline("settings.type", self.edit("persistent", "settings: {variant: 1}",
                                                 "settings: {variant: .inf}"), expect="any")

    # resource overrides
    def resources(self) -> None:
        specs: tuple[tuple[str, Expect], ...] = (
            ("size: [0, 0]", "error"), ("size: [-5, 10]", "error"),
            ("size: [100000, 100000]", "error"), ("size: [16384, 16384]", "any"),
            ("size: 0", "error"), ("size: -1", "error"), ("size: 1e308", "error"),
            ("size: .nan", "error"), ("size: 16", "error"), ("size: huge", "error"),
            ("size: [32, 32, 32]", "error"), ("size: [1.5, 2.5]", "error"),
            ("size: {of: nosuch, scale: 0.5}", "error"), ("size: {of: source, scale: 1e-30}",
                                                          "error"),
            ("size: {of: source, scale: 0}", "error"), ("size: {of: chain, scale: 0.5}", "error"),
            ("mips: 100", "error"), ("mips: 0", "error"), ("mips: -3", "error"),
            ("mips: 2.5", "error"), ("mips: full", "any"), ("layers: 1000000", "error"),
            ("layers: 0", "error"), ("layers: 6, cube: true", "any"), ("samples: 3", "error"),
            ("format: rgba99f", "error"), ("format: 7", "error"), ("cube: maybe", "error"),
            ("size: {of: source, scale: 16}", "error"),
        )
        for spec, expect in specs:
            text = self.edit("mip_chain", "chain: {size: {of: source, scale: 0.5}, mips: 6}",
                             f"chain: {{{spec}}}")
            self.pipeline("resources.override", text, expect=expect,
                          renderable="16384" not in spec)
        self.pipeline("resources.override", self.edit(
            "persistent", "baked: {size: [64, 64]}", "baked: {size: [64, 64], layers: 1000000}"))
        self.pipeline("resources.override", self.edit(
            "persistent", "baked: {size: [64, 64]}", "baked: {size: [64, 64], mips: 100}"))
        self.pipeline("resources.override", self.edit(
            "raster", "passes:", "resources:\n  hdr: {size: [100000, 100000]}\npasses:"))

    # float and vector parameters
    def params(self) -> None:
        for value in ("1e308", "-1e308", ".inf", "-.inf", ".nan", "3.5e38", "'abc'", "[1]",
                      "null"):
            self.pipeline("params.float", self.edit("raster", "exposure: 1.0",
                                                    f"exposure: {value}"))
        for value in ("[.nan, 0.0, 0.0]", "[1e308, 0.0, 0.0]", "[0.0, 0.0]", "[a, b, c]",
                      "[.inf, .inf, .inf]", "1.0"):
            self.pipeline("params.vector", self.edit("triangle", "background: [0.0, 0.0, 0.0]",
                                                     f"background: {value}"))
        self.pipeline("params.vector", self.edit("fan_in", "color_b: [1, 0, 0, 1]",
                                                 "color_b: [1, 0, 0, .nan]"))
        for value in ("1e308", "2.5", "-1", "0", "4294967296", "99999999999999999999"):
            self.pipeline("params.int", self.edit("raster", "resolution: 2048",
                                                  f"resolution: {value}"))
        self.pipeline("params.int", self.edit("raster", "pcf_radius: 1", "pcf_radius: -1"))
        self.pipeline("params.int", self.edit("reference_pt", "max_bounces: 8",
                                              "max_bounces: 1000000"))
        self.pipeline("params.enum", self.edit("raster", "operator: aces", "operator: nope"))
        self.pipeline("params.unknown", self.edit("raster", "operator: aces", "operatr: aces"))
        self.pipeline("params.repeat", self.edit("mip_chain", "repeat: {m: [1, 5]}",
                                                 "repeat: {m: [1, 100000]}"))
        self.pipeline("params.repeat", self.edit("mip_chain", "repeat: {m: [1, 5]}",
                                                 "repeat: {m: [1, 'settings.nosuch']}"))
        self.pipeline("params.repeat", self.edit("mip_chain", "repeat: {m: [1, 5]}",
                                                 "repeat: {m: [1, '10 ** 10']}"))
        self.pipeline("params.repeat", self.edit("mip_chain", '"chain@mip{m - 1}"',
                                                 '"chain@mip{m ** 99}"'))
        self.pipeline("wiring.range", self.edit("mip_chain", "chain@mip0}", "chain@mip99}"))
        self.pipeline("wiring.range", self.edit("mip_chain", "chain@mip0}", "chain@mips5-2}"))
        self.pipeline("wiring.cycle", self.edit("fan_in", "reads: {a: ramp, b: checks}",
                                                "reads: {a: ramp, b: hdr}"))

    # --set and other arguments
    def arguments(self) -> None:
        raster = {"pipeline.yaml": self.p["raster"].encode()}
        for value in ("!!python/object:os.system x", "[1, 2", "{a: b", "!!binary AAAA",
                      "*a", "!!float abc"):
            self.add("args.set_parse",
                     _graph("pipeline.yaml", "--set", f"tonemap.exposure={value}"), raster)
        sets: tuple[tuple[str, Expect], ...] = (
            ("tonemap.exposure=.nan", "error"), ("tonemap.exposure=1e308", "error"),
            ("tonemap.exposure=[.nan]", "error"), ("settings.msaa=2.5", "error"),
            ("settings.shadow_cascades=9", "error"), ("settings.aliasing=maybe", "error"),
            ("nosuch.param=1", "error"), ("tonemap.nosuch=1", "error"), ("=1", "error"),
            ("tonemap.exposure", "error"), ("tonemap=1", "error"), (".=1", "error"),
            ("shadows.resolution=1e308", "error"), ("settings.msaa=8", "any"),
            ("tonemap.exposure=&a 1", "any"), ("settings.aliasing=no", "error"),
            ("settings.msaa=true", "error"),
        )
        for item, expect in sets:
            self.add("args.set_value", _graph("pipeline.yaml", "--set", item), raster,
                     expect=expect)
        for size in SIZES:
            self.add("args.size", _graph("pipeline.yaml", "--size", size), raster)
        for extra in (("--features", "sunn"), ("--features", ",,,"), ("--random-order", "abc"),
                      ("--format", "xml"), ("--scene", "nosuch.glb"), ("--scene", "."),
                      ("--nosuch",)):
            self.add("args.other", _graph("pipeline.yaml", *extra), raster,
                     expect="any" if extra[1:] == (",,,",) else "error")
        # an empty --scene is no scene
        self.add("args.other", _graph("pipeline.yaml", "--scene", ""), raster, expect="any")
        self.add("args.no_pipeline", ("graph",))

    # glTF scenes (graph loads them for their features)
    def gltf(self) -> None:
        def scene_case(kind: str, change: Callable[[Scene], None], expect: Expect = "error",
                       **kw: Any) -> None:
            scene = quad_scene()
            change(scene)
            self.add(kind, _graph("pipeline.yaml", "--scene", scene.main),
                     {**scene.encoded(), "pipeline.yaml": self.p["raster"].encode()},
                     expect=expect, mentions=scene.main, **kw)

        def buffer_uri(uri: str) -> Callable[[Scene], None]:
            return lambda s: s.doc["buffers"][0].__setitem__("uri", uri)

        for uri in ("../outside.bin", "../../../../etc/passwd", "sub/../../x.bin"):
            scene_case("gltf.uri_outside", buffer_uri(uri))
        for uri in ("/etc/passwd", "/dev/zero", "file:///etc/passwd", "http://example.com/a.bin",
                    "C:\\Windows\\x.bin", "%2Fetc%2Fpasswd", "scene.bin%00.png"):
            scene_case("gltf.uri_absolute", buffer_uri(uri))
        scene_case("gltf.uri_device", buffer_uri("zero.bin"), links={"zero.bin": "/dev/zero"})
        scene_case("gltf.uri_device", buffer_uri("up.bin"), links={"up.bin": "/etc/passwd"})
        scene_case("gltf.uri_device", lambda s: s.doc["images"][0].__setitem__("uri", "."))
        scene_case("gltf.uri_device", buffer_uri("fifo.bin"), fifos=("fifo.bin",))
        for name, kw in (("zero.gltf", {"links": {"zero.gltf": "/dev/zero"}}),
                         ("fifo.glb", {"fifos": ("fifo.glb",)}), ("folder.gltf",
                                                                  {"folders": ("folder.gltf",)})):
            self.add("gltf.device", _graph("pipeline.yaml", "--scene", name),
                     {"pipeline.yaml": self.p["raster"].encode()}, mentions=name, **kw)
        scene_case("gltf.uri_data", buffer_uri("data:application/octet-stream;base64,!!!"))
        scene_case("gltf.uri_data", buffer_uri("data:,short"))
        for length in (10, 10**12, -5, "160", 1.5, None):
            scene_case("gltf.byte_length", lambda s, n=length: s.doc["buffers"][0].__setitem__(
                "byteLength", n))
        scene_case("gltf.byte_length", lambda s: s.files.__setitem__(
            "scene.bin", s.files["scene.bin"] + b"\0" * 4096))
        scene_case("gltf.byte_length", lambda s: s.doc["bufferViews"][0].__setitem__(
            "byteOffset", 2**40))
        for w, h in ((65535, 65535), (16385, 16385), (0, 0)):
            scene_case("gltf.png_header", lambda s, w=w, h=h: s.files.__setitem__(
                "base.png", png_claiming(w, h)))
        scene_case("gltf.png_header", lambda s: s.files.__setitem__("base.png", b"GIF89a" * 4))
        scene_case("gltf.camera_zero_scale", lambda s: s.doc["nodes"][1].__setitem__(
            "scale", [0, 0, 0]))
        scene_case("gltf.camera_zero_scale", lambda s: s.doc["nodes"][1].__setitem__(
            "scale", [1, 1e-30, 1]), expect="any")
        for cam in ({"yfov": 0, "znear": 0.1}, {"yfov": 0.8, "znear": 0},
                    {"yfov": 0.8, "znear": 1, "zfar": 0.5}, {"yfov": 1e308, "znear": 0.1},
                    {"yfov": 0.8, "znear": 0.1, "aspectRatio": -1}):
            scene_case("gltf.camera", lambda s, c=cam: s.doc["cameras"][0].__setitem__(
                "perspective", c))
        scene_case("gltf.camera", lambda s: s.doc["cameras"][0].update(
            {"type": "orthographic", "orthographic": {"xmag": 0, "ymag": 0, "znear": 0,
                                                      "zfar": 0}}))
        for value in ("abc", [1, 2], [float("nan"), 0, 0], None, {"x": 1}):
            scene_case("gltf.translation", lambda s, v=value: s.doc["nodes"][0].__setitem__(
                "translation", v), expect="any" if value is None else "error")
        scene_case("gltf.translation", lambda s: s.doc["nodes"][0].__setitem__(
            "translation", [1e308, 1e308, 1e308]))
        scene_case("gltf.translation", lambda s: s.doc["nodes"][0].__setitem__(
            "scale", [3e38, 3e38, 3e38]), expect="any")
        scene_case("gltf.translation", lambda s: s.doc["nodes"][0].__setitem__(
            "matrix", [1] * 15))
        scene_case("gltf.translation", lambda s: s.doc["nodes"][0].__setitem__(
            "rotation", [0, 0, 0, 0]), expect="any")
        for value in ("4", 4.0, -1, 2**40, None, True):
            scene_case("gltf.count", lambda s, v=value: s.doc["accessors"][0].__setitem__(
                "count", v))
        scene_case("gltf.count", lambda s: s.doc["accessors"][0].__setitem__(
            "componentType", 9999))
        scene_case("gltf.count", lambda s: s.doc["accessors"][0].__setitem__("type", "VEC7"))
        scene_case("gltf.count", lambda s: s.doc["bufferViews"][0].__setitem__("byteStride", 3))
        scene_case("gltf.no_primitives", lambda s: s.doc["meshes"][0].__setitem__(
            "primitives", []))
        scene_case("gltf.no_primitives", lambda s: s.doc["meshes"][0].__setitem__(
            "primitives", [{}]))
        scene_case("gltf.no_primitives", lambda s: s.doc["meshes"][0]["primitives"][0].__setitem__(
            "mode", 0), expect="any")
        lights = ("extensions", "KHR_lights_punctual", "lights")
        for light in ({"type": "point", "intensity": -5}, {"type": "point", "color": [-1, 0, 0]},
                      {"type": "spot", "spot": {"innerConeAngle": 1, "outerConeAngle": 0.1}},
                      {"type": "point", "range": -1}, {"type": "nosuch"},
                      {"type": "directional", "intensity": float("inf")},
                      {"type": "point", "intensity": 1e308}):
            scene_case("gltf.light", lambda s, li=light: _set_path(s.doc, (*lights, 1), li))
        scene_case("gltf.light", lambda s: _set_path(s.doc, (*lights, 1, "intensity"),
                                                         huge_int(400)))
        scene_case("gltf.light", lambda s: s.doc["nodes"][3].__setitem__(
            "extensions", {"KHR_lights_punctual": {"light": 7}}))
        ext = ("materials", 0, "extensions", "KHR_materials_emissive_strength", "emissiveStrength")
        for value in (-2.0, float("nan"), "abc", 1e308, 3.5e38):
            scene_case("gltf.emissive", lambda s, v=value: _set_path(s.doc, ext, v))
        scene_case("gltf.emissive", lambda s: _set_path(s.doc, ext, 3.4e38), expect="any")
        scene_case("gltf.emissive", lambda s: s.doc["materials"][0].__setitem__(
            "emissiveFactor", [-1, 0, 0]))
        scene_case("gltf.hierarchy", lambda s: s.doc["nodes"][0].__setitem__("children", [0]))
        scene_case("gltf.hierarchy", lambda s: s.doc["nodes"][0].__setitem__("children", [99]))
        scene_case("gltf.hierarchy", lambda s: s.doc.__setitem__("scene", 5))

        def deep_nodes(s: Scene) -> None:
            nodes = s.doc["nodes"]
            start = len(nodes)
            nodes[0]["children"] = [start]
            nodes.extend({"children": [start + i + 1]} for i in range(1999))
            nodes.append({"mesh": 0})
        scene_case("gltf.hierarchy", deep_nodes, expect="any")
        scene_case("gltf.extensions", lambda s: s.doc.__setitem__(
            "extensionsRequired", ["KHR_nosuch"]))
        scene_case("gltf.extensions", lambda s: s.doc.__setitem__("extensionsUsed", "oops"))
        for where in (("extensions",), ("extensions", "KHR_lights_punctual"),
                      ("extensions", "KHR_lights_punctual", "lights"),
                      ("nodes", 2, "extensions"), ("nodes", 2, "extensions", "KHR_lights_punctual"),
                      ("materials", 0, "extensions"),
                      ("materials", 0, "extensions", "KHR_materials_emissive_strength"),
                      ("materials", 0, "pbrMetallicRoughness", "baseColorTexture", "extensions")):
            for value in (5, [1], "x"):
                scene_case("gltf.extensions", lambda s, w=where, v=value: _set_path(s.doc, w, v),
                           expect="any")
        # Python refuses to parse integers of more than 4300 digits (a ValueError)
        scene_case("gltf.huge_int", lambda s: s.doc.__setitem__("scene", huge_int(5000)))
        scene_case("gltf.huge_int", lambda s: s.doc["accessors"][0].__setitem__(
            "count", huge_int(400)))
        scene_case("gltf.version", lambda s: s.doc["asset"].__setitem__("version", "1.0"))
        scene_case("gltf.version", lambda s: s.doc.pop("asset"))

        def glb_case(kind: str, data: bytes, expect: Expect = "error") -> None:
            self.add(kind, _graph("pipeline.yaml", "--scene", "scene.glb"),
                     {"scene.glb": data, "pipeline.yaml": self.p["raster"].encode()},
                     expect=expect, mentions="scene.glb")

        glb_case("glb.valid", quad_glb(), expect="any")
        glb_case("glb.version", quad_glb(version=1))
        glb_case("glb.version", quad_glb(version=3))
        glb_case("glb.chunk_type", quad_glb(json_type=b"XXXX"))
        glb_case("glb.chunk_type", quad_glb(bin_type=b"BIN?"))
        glb_case("glb.chunk_type", quad_glb(json_type=b"BIN\0", bin_type=b"JSON"))
        good = quad_glb()
        glb_case("glb.truncated", good[: len(good) // 2])
        glb_case("glb.truncated", good[:11])
        glb_case("glb.length", good[:8] + struct.pack("<I", 2**31) + good[12:])
        glb_case("glb.length", good[:12] + struct.pack("<I", 2**31) + good[16:])
        glb_case("glb.length", good[:12] + struct.pack("<I", 0) + good[16:])
        glb_case("glb.not_glb", b"glTF" + b"\xff" * 60)
        huge = quad_scene()
        huge.doc["scene"] = huge_int(5000)
        glb_case("gltf.huge_int", glb_bytes(huge.doc, huge.files["scene.bin"]))

    # .hdr environments and render arguments (these need a GPU)
    def hdr_and_render(self) -> None:
        def env_case(kind: str, data: bytes | None, expect: Expect = "error",
                     name: str = "env.hdr", **kw: Any) -> None:
            files = {name: data} if data is not None else {}
            self.add(kind, _render("--env", name), files, expect=expect, mentions=name or None,
                     **kw)

        env_case("hdr.tiny", hdr_bytes([[(1.0, 1.0, 1.0)]]))
        env_case("hdr.tiny", hdr_bytes([[(1.0, 1.0, 1.0), (2.0, 2.0, 2.0)]]))
        env_case("hdr.huge_header", hdr_bytes(resolution=b"-Y 100000 +X 100000"))
        env_case("hdr.huge_header", hdr_bytes(resolution=b"-Y 1 +X 4294967296"))
        env_case("hdr.truncated", self.panorama[: len(self.panorama) - 100])
        env_case("hdr.truncated", self.panorama[: self.panorama.index(b"-Y")])
        env_case("hdr.resolution", hdr_bytes(resolution=b"-Y 0 +X 0"))
        env_case("hdr.resolution", hdr_bytes(resolution=b"-Y -8 +X 16"))
        env_case("hdr.resolution", hdr_bytes(resolution=b"+X 16 +X 8"))
        env_case("hdr.resolution", hdr_bytes(resolution=b"-Y " + b"9" * 5000 + b" +X 16"))
        env_case("hdr.not_hdr", tiny_png(16, 8))
        env_case("hdr.empty_path", None, name="")
        self.add("hdr.folder", _render("--env", "envdir"), folders=("envdir",),
                 mentions="envdir")
        self.add("hdr.device", _render("--env", "zero.hdr"), links={"zero.hdr": "/dev/zero"},
                 mentions="zero.hdr")
        env_case("hdr.missing", None, name="nosuch.hdr")
        # the largest radiance RGBE can hold (mantissa 255, exponent 255): finite, but
        # sums and products of it are not
        brightest = b"".join(b"\xff\xff\xff\xff" for _ in range(16 * 8))
        env_case("hdr.extreme", b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 8 +X 16\n" + brightest,
                 expect="any")
        env_case("hdr.valid", self.panorama, expect="any")
        self.add("render.resource", _render("--resource", "nosuch", "--env", "none"))
        self.add("render.output", _render(output="blocker/x.png"), {"blocker": b""},
                 mentions="blocker")
        self.add("render.output", _render(output="outdir"), folders=("outdir",),
                 mentions="outdir")
        self.add("render.output", _render(output="out.txt"), mentions="out.txt")
        self.add("render.output", _render(output=""))
        for extra in (("--frames", "0"), ("--spp", "-1"), ("--camera", "5"), ("--camera", "-1"),
                      ("--frames", "abc"), ("--pipeline", "nosuch.yaml")):
            self.add("render.args", _render(*extra, "--env", "none"),
                     mentions="nosuch.yaml" if "nosuch.yaml" in extra else None)

    def build(self) -> list[Case]:
        for group in (self.pipeline_bytes, self.pipeline_nesting, self.when, self.settings,
                      self.resources, self.params, self.arguments, self.gltf,
                      self.hdr_and_render):
            group()
        return self.cases


# -- random cases ----------------------------------------------------------------------------


def _random_pipeline_case(rng: random.Random, pipelines: dict[str, str]) -> Case:
    base = rng.choice(sorted(pipelines))
    text = pipelines[base]
    roll = rng.random()
    if roll < 0.45:
        mutated, what = mutate_yaml_value(text, rng)
        data, kind = mutated.encode(), "random.yaml_value"
    elif roll < 0.75:
        mutated, what = mutate_lines(text, rng)
        data, kind = mutated.encode(), "random.yaml_lines"
    elif roll < 0.9:
        data, kind, what = flip_bytes(text.encode(), rng, rng.randint(1, 4)), \
            "random.yaml_bytes", "bit flips"
    else:
        # a line of another pipeline spliced in where it does not belong
        line = rng.choice(rng.choice(sorted(pipelines.values())).splitlines(keepends=True))
        lines = text.splitlines(keepends=True)
        lines.insert(rng.randrange(len(lines) + 1), line)
        data, kind, what = "".join(lines).encode(), "random.yaml_splice", line.strip()
    return Case("", kind, _graph("pipeline.yaml"), {"pipeline.yaml": data}, expect="any",
                mentions="pipeline.yaml", detail=f"{base}.yaml: {what}",
                render_argv=_render("--pipeline", "pipeline.yaml", "--env", "none"))


def _random_set_case(rng: random.Random, pipelines: dict[str, str]) -> Case:
    base = rng.choice(sorted(pipelines))
    data = _yaml_round_trip(pipelines[base])
    passes = data.get("passes") or {}
    name = rng.choice(sorted(passes))
    params = sorted((passes[name] or {}).get("params") or {}) or ["exposure"]
    key = rng.choice([*params, "settings"])
    target = (f"settings.{rng.choice(['msaa', 'shadow_cascades', 'aliasing', 'jitter', 'x'])}"
              if key == "settings" else f"{name}.{key}")
    argv = _graph("pipeline.yaml", "--set", f"{target}={rng.choice(SET_VALUES)}")
    if rng.random() < 0.3:
        argv += ("--size", rng.choice((*SIZES, "1x1", "16384x1", "33x17")))
    return Case("", "random.args", argv, {"pipeline.yaml": pipelines[base].encode()},
                expect="any", detail=f"{base}.yaml")


def _random_gltf_case(rng: random.Random, scenes: list[Scene], pipeline: str) -> Case:
    scene = rng.choice(scenes).copy()
    roll = rng.random()
    files = dict(scene.files)
    if roll < 0.6:
        kind, what = "random.gltf_value", mutate_json_doc(scene.doc, rng)
        main = json.dumps(scene.doc, indent=1).encode()
    elif roll < 0.8:
        kind, what = "random.gltf_buffer_bytes", "bit flips in the buffer"
        main = json.dumps(scene.doc, indent=1).encode()
        bins = sorted(n for n in files if n.endswith(".bin"))
        if bins:
            target = rng.choice(bins)
            files[target] = flip_bytes(files[target], rng, rng.randint(1, 8))
    else:
        kind, what = "random.gltf_text_bytes", "bit flips in the JSON"
        main = flip_bytes(json.dumps(scene.doc, indent=1).encode(), rng, rng.randint(1, 3))
    files[scene.main] = main
    files["pipeline.yaml"] = pipeline.encode()
    return Case("", kind, _graph("pipeline.yaml", "--scene", scene.main), files, expect="any",
                mentions=scene.main, detail=f"{scene.main}: {what}",
                render_argv=_render(scene.main, "--env", "none"))


def _random_glb_case(rng: random.Random, pipeline: str) -> Case:
    data = quad_glb()
    region = rng.choice(("header", "json", "bin"))
    json_len = struct.unpack_from("<I", data, 12)[0]
    span = {"header": (0, 20), "json": (20, 20 + json_len),
            "bin": (28 + json_len, len(data))}[region]
    data = flip_bytes(data, rng, rng.randint(1, 4), span)
    return Case("", "random.glb_bytes", _graph("pipeline.yaml", "--scene", "scene.glb"),
                {"scene.glb": data, "pipeline.yaml": pipeline.encode()}, expect="any",
                mentions="scene.glb", detail=f"bit flips in the {region}",
                render_argv=_render("scene.glb", "--env", "none"))


def _random_hdr_case(rng: random.Random, panorama: bytes) -> Case:
    body = panorama.index(b"\n", panorama.index(b"-Y")) + 1
    if rng.random() < 0.7:
        data = flip_bytes(panorama, rng, rng.randint(1, 6), (body, len(panorama)))
        what = "pixels"
    else:
        data = flip_bytes(panorama, rng, rng.randint(1, 2), (0, body))
        what = "header"
    return Case("", "random.hdr_bytes", _render("--env", "env.hdr"), {"env.hdr": data},
                expect="any", mentions="env.hdr", detail=f"bit flips in the {what}")


def random_cases(rng: random.Random, count: int, pipelines: dict[str, str],
                 scenes: list[Scene], panorama: bytes) -> list[Case]:
    makers: list[tuple[float, Callable[[], Case]]] = [
        (0.45, lambda: _random_pipeline_case(rng, pipelines)),
        (0.15, lambda: _random_set_case(rng, pipelines)),
        (0.25, lambda: _random_gltf_case(rng, scenes, pipelines["raster"])),
        (0.10, lambda: _random_glb_case(rng, pipelines["raster"])),
        (0.05, lambda: _random_hdr_case(rng, panorama)),
    ]
    weights = [w for w, _ in makers]
    return [rng.choices(makers, weights)[0][1]() for _ in range(count)]


# -- the whole set ---------------------------------------------------------------------------

TARGETED_CLASSES = (
    "yaml.non_utf8", "yaml.nul", "yaml.huge_file", "yaml.too_many_passes", "yaml.deep_flow",
    "yaml.deep_json", "yaml.deep_block", "yaml.billion_laughs", "yaml.merge_key",
    "when.type_error", "when.deep", "settings.msaa", "settings.shadow_cascades",
    "resources.override", "params.float", "params.vector", "args.set_parse",
    "args.set_value", "yaml.tag", "render.resource", "render.output", "gltf.uri_outside",
    "gltf.uri_absolute", "gltf.uri_device", "gltf.byte_length", "gltf.png_header",
    "gltf.camera_zero_scale", "glb.chunk_type", "glb.version", "gltf.translation",
    "gltf.count", "gltf.no_primitives", "gltf.light", "gltf.emissive", "hdr.tiny",
    "hdr.huge_header", "hdr.truncated", "hdr.not_hdr", "hdr.folder", "hdr.empty_path",
    # found by this fuzzer: devices and FIFOs as input files, 5000-digit integers,
    # extension objects of the wrong type
    "yaml.device", "gltf.device", "yaml.huge_int", "gltf.huge_int", "hdr.resolution",
    "gltf.extensions",
)


def generate_cases(seed: int = DEFAULT_SEED, count: int = DEFAULT_COUNT) -> list[Case]:
    """The targeted cases, then ``count`` random ones; names are ``NNN-class``. A seeded
    sample of up to RENDER_SAMPLE cases that may be valid, of as many classes, carries
    ``render_argv``."""
    rng = random.Random(seed)
    pipelines = shipped_pipelines()
    panorama = shipped_panorama()
    cases = _Targets(pipelines, panorama).build()
    # targeted cases that may be valid render too: extreme but legal values
    for case in cases:
        if case.expect == "any" and case.command == "graph" and case.renderable:
            scene = next((a for a in case.argv if a.endswith((".gltf", ".glb"))), None)
            if scene is not None:
                case.render_argv = _render(scene, "--env", "none")
            elif len(case.argv) == 2 and "pipeline.yaml" in case.files:
                case.render_argv = _render("--pipeline", "pipeline.yaml", "--env", "none")
    cases += random_cases(rng, count, pipelines, shipped_scenes(), panorama)
    # one case of each of RENDER_SAMPLE classes, so no class with many cases crowds the
    # sample
    by_kind: dict[str, list[Case]] = {}
    for case in cases:
        if case.render_argv is not None:
            by_kind.setdefault(case.kind, []).append(case)
    kinds = sorted(by_kind)
    rng.shuffle(kinds)
    keep = {id(rng.choice(by_kind[kind])) for kind in kinds[:RENDER_SAMPLE]}
    for i, case in enumerate(cases):
        if id(case) not in keep:
            case.render_argv = None
        slug = re.sub(r"[^A-Za-z0-9]+", "-", case.kind).strip("-")
        case.name = f"{i:03d}-{slug}"[:60]
    return cases


def write_cases(cases: list[Case], out_dir: Path) -> list[Path]:
    return [case.write(out_dir / case.name) for case in cases]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out_dir", type=Path)
    parser.add_argument("--seed", type=int, default=DEFAULT_SEED)
    parser.add_argument("--count", type=int, default=DEFAULT_COUNT,
                        help="random cases on top of the targeted ones")
    args = parser.parse_args(argv)
    cases = generate_cases(args.seed, args.count)
    write_cases(cases, args.out_dir)
    kinds: dict[str, int] = {}
    for case in cases:
        kinds[case.kind.split(":")[0]] = kinds.get(case.kind.split(":")[0], 0) + 1
    print(f"wrote {len(cases)} cases to {args.out_dir} "
          f"({sum(c.render_argv is not None for c in cases)} with a render)")
    for kind, n in sorted(kinds.items()):
        print(f"  {kind}: {n}")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(REPO))
    sys.exit(main())
