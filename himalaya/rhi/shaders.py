"""GLSL -> SPIR-V through glslc, with a dependency-aware disk cache and hot reload.

Cache entries live under ``$XDG_CACHE_HOME/himalaya/shaders``. An entry is keyed by
the source file's path and contents, the defines, the stage and the glslc version;
with the SPIR-V it records every included file with its content hash (from glslc's
depfile), and a cache hit re-hashes those files, so editing an include invalidates
every shader that uses it. Pure Python plus a subprocess: no Vulkan needed.

An entry is one file, ``<key>.shader``, written and verified by ``cache_files``: the
record and the SPIR-V travel together so no reader can pair one write's record with
another's SPIR-V. Nothing outside himalaya reads it, so the seal is a header.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import re
import shutil
import struct
import subprocess
import tempfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from himalaya.rhi.cache_files import cache_root, read_verified, write_atomic

log = logging.getLogger("himalaya.shaders")

STAGES: dict[str, str] = {
    ".comp": "compute",
    ".vert": "vertex",
    ".frag": "fragment",
    ".geom": "geometry",
    ".tesc": "tesscontrol",
    ".tese": "tesseval",
    ".rgen": "rgen",
    ".rchit": "rchit",
    ".rmiss": "rmiss",
    ".rahit": "rahit",
    ".rint": "rint",
    ".rcall": "rcall",
    ".mesh": "mesh",
    ".task": "task",
}
_STAGE_ALIASES = {ext[1:]: stage for ext, stage in STAGES.items()}

_DIAGNOSTIC = re.compile(r"^(?P<file>.+?):(?P<line>\d+): (?P<kind>error|warning): (?P<message>.*)$")
_FILE_ERROR = re.compile(r"^(?P<file>.+?): (?P<kind>error): (?P<message>.*)$")

ReloadListener = Callable[[set[Path]], None]

ENTRY_SUFFIX = ".shader"
# an entry's payload: the record's length, the JSON record of dependencies, the SPIR-V
_RECORD_SIZE = struct.Struct("<I")


def default_shader_root() -> Path:
    env = os.environ.get("HIMALAYA_SHADER_DIR")
    return Path(env).resolve() if env else Path(__file__).resolve().parents[2] / "shaders"


def default_cache_dir() -> Path:
    return cache_root("shaders")


@cache
def glslc_version(glslc: str) -> str:
    out = subprocess.run([glslc, "--version"], capture_output=True, text=True, check=True)
    return out.stdout.strip()


@dataclass(frozen=True)
class Diagnostic:
    file: Path | None
    line: int | None
    message: str


class ShaderCompileError(Exception):
    """A glslc failure, pointing at the first error's file and line."""

    def __init__(
        self,
        file: Path | None,
        line: int | None,
        message: str,
        display: str,
        details: list[Diagnostic],
        log_text: str,
    ) -> None:
        self.file = file
        self.line = line
        self.message = message
        self.display = display
        self.diagnostics = details
        self.log = log_text
        super().__init__(self._text())

    def _text(self) -> str:
        where = f"{self.display}:{self.line}" if self.line is not None else self.display
        return f"{where}: error: {self.message}"


def _sha256_file(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _stat(path: Path) -> tuple[int, int]:
    st = path.stat()
    return (st.st_mtime_ns, st.st_size)


def parse_depfile(text: str) -> list[Path]:
    """Prerequisites of a make-style depfile (``target: dep dep``), escapes honoured."""
    body = text.replace("\\\n", " ")
    _, _, deps = body.partition(": ")
    out, current, escaped = [], [], False
    for ch in deps:
        if escaped:
            current.append(ch)
            escaped = False
        elif ch == "\\":
            escaped = True
        elif ch.isspace():
            if current:
                out.append(Path("".join(current)))
                current = []
        else:
            current.append(ch)
    if current:
        out.append(Path("".join(current)))
    return out


@dataclass
class _Entry:
    source: Path
    spirv: bytes
    # every file the SPIR-V depends on (the source included), with its stat at compile time
    stats: dict[Path, tuple[int, int]]
    stale: bool = False


@dataclass(frozen=True)
class _Request:
    source: Path
    source_bytes: bytes
    stage: str
    defines: tuple[tuple[str, str], ...]


class ShaderCompiler:
    def __init__(
        self,
        shader_root: Path | str | None = None,
        *,
        cache_dir: Path | str | None = None,
        glslc: str | None = None,
    ) -> None:
        self.root = (
            Path(shader_root).resolve() if shader_root is not None else default_shader_root()
        )
        self.include_dirs = [self.root / "common"]
        self.cache_dir = Path(cache_dir) if cache_dir is not None else default_cache_dir()
        found = glslc or shutil.which("glslc")
        if found is None:
            raise RuntimeError("glslc not found on PATH (install shaderc's glslc)")
        self.glslc = found
        # how many times glslc actually compiled something (cache effectiveness, tests)
        self.glslc_runs = 0
        self._memory: dict[tuple[Path, str, tuple[tuple[str, str], ...]], _Entry] = {}
        self._listeners: list[ReloadListener] = []

    # -- paths ---------------------------------------------------------------------------

    def resolve(self, path: str | Path) -> Path:
        p = Path(path)
        return (p if p.is_absolute() else self.root / p).resolve()

    def display(self, path: Path) -> str:
        """A path as errors show it: relative to the folder holding the shader root."""
        try:
            return str(path.resolve().relative_to(self.root.parent))
        except ValueError:
            return str(path)

    # -- compilation ---------------------------------------------------------------------

    def compile(
        self, path: str | Path, defines: Mapping[str, str] | None = None, stage: str | None = None
    ) -> bytes:
        source = self.resolve(path)
        stage_name = self._stage(source, stage)
        define_items = tuple(sorted((str(k), str(v)) for k, v in (defines or {}).items()))
        mem_key = (source, stage_name, define_items)

        entry = self._memory.get(mem_key)
        if entry is not None and not entry.stale and self._unchanged(entry):
            return entry.spirv

        if not source.is_file():
            raise ShaderCompileError(
                source, None, "shader file not found", self.display(source), [], ""
            )
        request = _Request(source, source.read_bytes(), stage_name, define_items)
        key = self._key(request)

        spirv, deps = self._load_disk(key)
        if spirv is None:
            spirv, deps = self._run_glslc(request)
            self._store_disk(key, spirv, deps)
        assert deps is not None
        self._memory[mem_key] = _Entry(source, spirv, {d: _stat(d) for d in deps})
        return spirv

    def _stage(self, source: Path, stage: str | None) -> str:
        if stage is not None:
            return _STAGE_ALIASES.get(stage, stage)
        found = STAGES.get(source.suffix)
        if found is None:
            raise ValueError(
                f"cannot infer the shader stage of '{source.name}' from its extension; pass stage="
            )
        return found

    def _key(self, r: _Request) -> str:
        h = hashlib.sha256()
        for part in (glslc_version(self.glslc), str(r.source), r.stage, repr(r.defines)):
            h.update(part.encode())
            h.update(b"\0")
        h.update(hashlib.sha256(r.source_bytes).digest())
        for d in self.include_dirs:
            h.update(str(d).encode())
        return h.hexdigest()[:40]

    @staticmethod
    def _unchanged(entry: _Entry) -> bool:
        try:
            return all(_stat(p) == s for p, s in entry.stats.items())
        except OSError:
            return False

    def entry_path(self, key: str) -> Path:
        return self.cache_dir / f"{key}{ENTRY_SUFFIX}"

    def _load_disk(self, key: str) -> tuple[bytes | None, list[Path] | None]:
        payload = read_verified(self.entry_path(key))
        if payload is None:
            return None, None
        try:
            (size,) = _RECORD_SIZE.unpack_from(payload)
            end = _RECORD_SIZE.size + size
            recorded = json.loads(payload[_RECORD_SIZE.size : end])
            deps = [Path(p) for p in recorded["deps"]]
            for p in deps:
                if _sha256_file(p) != recorded["deps"][str(p)]:
                    return None, None  # an include changed: stale, not corrupt
        except (OSError, ValueError, KeyError, TypeError, struct.error):
            return None, None
        return payload[end:], deps

    def _store_disk(self, key: str, spirv: bytes, deps: list[Path]) -> None:
        try:
            record = json.dumps({"deps": {str(p): _sha256_file(p) for p in deps}}).encode()
            write_atomic(self.entry_path(key), _RECORD_SIZE.pack(len(record)) + record + spirv)
        except OSError as exc:
            log.warning("shader cache not written (%s)", exc)

    def _run_glslc(self, r: _Request) -> tuple[bytes, list[Path]]:
        with tempfile.TemporaryDirectory(prefix="himalaya-glslc-") as tmp:
            out = Path(tmp) / "out.spv"
            depfile = Path(tmp) / "out.d"
            cmd = [self.glslc, "--target-env=vulkan1.3", "-O", f"-fshader-stage={r.stage}"]
            for d in self.include_dirs:
                cmd.append(f"-I{d}")
            cmd += ["-MD", "-MF", str(depfile), "-o", str(out)]
            cmd += [f"-D{k}={v}" if v != "" else f"-D{k}" for k, v in r.defines]
            if b"#version" not in r.source_bytes:
                cmd.append("-std=460")
            cmd.append(str(r.source))
            self.glslc_runs += 1
            proc = subprocess.run(cmd, capture_output=True, text=True, cwd=self.root)
            if proc.returncode != 0:
                raise self._error(r.source, proc.stderr + proc.stdout)
            if proc.stderr.strip():
                log.warning("%s", proc.stderr.strip())
            spirv = out.read_bytes()
            deps = parse_depfile(depfile.read_text()) if depfile.exists() else []
        resolved = {r.source} | {(p if p.is_absolute() else self.root / p).resolve() for p in deps}
        return spirv, sorted(resolved)

    def _error(self, source: Path, text: str) -> ShaderCompileError:
        diagnostics: list[Diagnostic] = []
        for raw in text.splitlines():
            m = _DIAGNOSTIC.match(raw)
            if m and m["kind"] == "error":
                file = Path(m["file"])
                file = (file if file.is_absolute() else self.root / file).resolve()
                diagnostics.append(Diagnostic(file, int(m["line"]), m["message"].strip()))
                continue
            m = _FILE_ERROR.match(raw)
            if m and not raw.startswith("glslc:"):
                file = Path(m["file"])
                file = (file if file.is_absolute() else self.root / file).resolve()
                diagnostics.append(Diagnostic(file, None, m["message"].strip()))
            elif m:
                diagnostics.append(Diagnostic(source, None, m["message"].strip()))
        if not diagnostics:
            diagnostics.append(Diagnostic(source, None, text.strip() or "glslc failed"))
        first = diagnostics[0]
        file = first.file or source
        return ShaderCompileError(
            file, first.line, first.message, self.display(file), diagnostics, text
        )

    # -- dependencies and reload ---------------------------------------------------------

    def dependencies(self, path: str | Path) -> set[Path]:
        """Every file the compiled SPIR-V of ``path`` depends on, ``path`` itself included."""
        source = self.resolve(path)
        out: set[Path] = set()
        for entry in self._memory.values():
            if entry.source == source:
                out |= set(entry.stats)
        if not out:
            self.compile(source)
            return self.dependencies(source)
        return out

    def add_reload_listener(self, callback: ReloadListener) -> None:
        self._listeners.append(callback)

    def remove_reload_listener(self, callback: ReloadListener) -> None:
        if callback in self._listeners:
            self._listeners.remove(callback)

    def on_change(self, path: str | Path) -> set[Path]:
        """A file changed on disk: mark dependent entries stale, tell listeners which
        shader sources are affected, and return them."""
        changed = self.resolve(path)
        affected: set[Path] = set()
        for entry in self._memory.values():
            if changed in entry.stats:
                entry.stale = True
                affected.add(entry.source)
        if affected:
            for listener in list(self._listeners):
                listener(affected)
        return affected
