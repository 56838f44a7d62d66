"""One-token mutation testing for GLSL: does a test fail when one operator or constant of a
shader changes?

    python tools/mutate_glsl.py --snapshot /tmp/mutate-tree --file shaders/common/brdf.glsl
    python tools/mutate_glsl.py --list --file shaders/pt/pt_lights.glsl
    python tools/mutate_glsl.py --root /tmp/mutate-tree --max-mutants 30 --seed 1 --out r.json

Each mutant changes one token: ``+``/``-``, ``*``/``/`` (and their compound assignments),
``<``/``<=``, ``>``/``>=``, ``==``/``!=``, ``&&``/``||``, a float constant (0 -> 1, 1 -> 0,
any other value halved) or a dropped unary minus. Comments and preprocessor lines
(``#include``, ``#define``, ...) are never mutated.

A mutant is written into the file in place, under ``--root`` (by default this checkout;
``--snapshot DIR`` first copies the checkout's files to DIR and works there, so that
nobody else running tests in the checkout sees a mutant). The original bytes are kept in
a backup beside the file and written back after every mutant, on Ctrl-C and on SIGTERM
too; a backup left by a killed run is restored at the next start.

Before the tests run, every shader that includes the file (directly or not) and compiles
unmutated is compiled with glslc (a macro the renderer passes at run time, such as
``PARAMS_BINDING``, is defined as 0 when glslc names it undeclared): a mutant that breaks
one of them is *invalid*, not killed. Its optimized SPIR-V is compared with the
original's: *spirv_identical* marks a mutant that no consumer compiled this way can
observe (code under other defines is not seen). Then the file's tests run (``TEST_MAP``,
or ``--tests``) with ``pytest -x`` under a timeout: a failure kills the mutant, a pass
lets it survive, a timeout counts as killed. ``--compile-only`` stops after glslc, to
triage survivors; ``--only I,J`` reruns chosen mutants, numbered as ``--list`` prints
them. The shader cache (himalaya/rhi/shaders.py) keys entries by the source's bytes and
re-hashes every include, so each mutant is recompiled, never served from the cache.

Score: (killed + timeout) / (killed + timeout + survived); invalid mutants are left out.
"""

from __future__ import annotations

import argparse
import contextlib
import fnmatch
import json
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from types import FrameType

REPO = Path(__file__).resolve().parents[1]

DEFAULT_FILES = (
    "shaders/common/*.glsl",
    "shaders/pt/*.glsl",
    "shaders/pt/*.rgen",
    "shaders/pt/*.rchit",
    "shaders/pt/*.rahit",
    "shaders/pt/*.rmiss",
)

# shader file pattern -> tests that exercise it; the first matching pattern wins
TEST_MAP: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("shaders/common/brdf.glsl", ("tests/numerics",)),
    ("shaders/common/sampling.glsl", ("tests/numerics/test_sampling.py",)),
    ("shaders/common/punctual.glsl", ("tests/numerics/test_punctual.py",)),
    ("shaders/common/color.glsl", ("tests/numerics/test_color.py",)),
    ("shaders/common/mip_filter.glsl", ("tests/numerics/test_mip_filter.py",)),
    ("shaders/common/lighting.glsl", (
        "tests/raster/test_ibl_furnace.py", "tests/raster/test_forward_plus.py")),
    ("shaders/common/shadow*.glsl", (
        "tests/raster/test_cascade_reference.py", "tests/raster/test_shadow_cascades.py")),
    # the fast analytic cases first: with -x a killed mutant stops at its first failure
    ("shaders/pt/*", ("tests/pt/test_pt_analytic.py", "tests/pt/test_pt_render.py")),
    ("shaders/common/*", ("tests/numerics",)),
)

STAGE_OF_SUFFIX = {
    ".comp": "compute", ".vert": "vertex", ".frag": "fragment", ".geom": "geometry",
    ".tesc": "tesscontrol", ".tese": "tesseval", ".rgen": "rgen", ".rchit": "rchit",
    ".rmiss": "rmiss", ".rahit": "rahit", ".rint": "rint", ".rcall": "rcall",
    ".mesh": "mesh", ".task": "task",
}

BACKUP_SUFFIX = ".mutate-backup"

# --------------------------------------------------------------------------- lexing

_NUMBER = re.compile(
    r"(?:\d+\.\d*|\.\d+)(?:[eE][+-]?\d+)?(?:lf|LF|f|F)?"
    r"|\d+[eE][+-]?\d+(?:lf|LF|f|F)?"
    r"|0[xX][0-9a-fA-F]+[uU]?|\d+[uU]?"
)
_IDENTIFIER = re.compile(r"[A-Za-z_]\w*")
# longest first, so that "<=" is never read as "<" then "="
_OPERATORS = sorted(
    ("<<=", ">>=", "++", "--", "+=", "-=", "*=", "/=", "%=", "&=", "|=", "^=", "<=", ">=",
     "==", "!=", "&&", "||", "^^", "<<", ">>", "+", "-", "*", "/", "%", "<", ">", "=", "!",
     "~", "&", "|", "^", "?", ":", ";", ",", ".", "(", ")", "[", "]", "{", "}"),
    key=len, reverse=True,
)
_FLOAT = re.compile(r"(?P<value>(?:\d+\.\d*|\.\d+)(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+)"
                    r"(?P<suffix>lf|LF|f|F)?$")


@dataclass(frozen=True)
class Token:
    kind: str  # "number", "identifier", "operator"
    text: str
    offset: int
    line: int
    column: int


def _skip_preprocessor(text: str, pos: int) -> int:
    """End of the directive starting at ``pos``: the line, with its continuations."""
    while True:
        end = text.find("\n", pos)
        if end < 0:
            return len(text)
        if text[end - 1] != "\\":
            return end
        pos = end + 1


def tokens(text: str) -> Iterator[Token]:
    """The code tokens of GLSL source: comments and preprocessor lines are skipped."""
    pos, line, line_start, at_line_start = 0, 1, 0, True
    while pos < len(text):
        ch = text[pos]
        if ch == "\n":
            pos, line, line_start, at_line_start = pos + 1, line + 1, pos + 1, True
            continue
        if ch.isspace():
            pos += 1
            continue
        if at_line_start and ch == "#":
            end = _skip_preprocessor(text, pos)
            line += text.count("\n", pos, end)
            pos = end
            continue
        at_line_start = False
        if text.startswith("//", pos):
            end = text.find("\n", pos)
            pos = len(text) if end < 0 else end
            continue
        if text.startswith("/*", pos):
            end = text.find("*/", pos + 2)
            end = len(text) if end < 0 else end + 2
            newlines = text.count("\n", pos, end)
            if newlines:
                line += newlines
                line_start = text.rfind("\n", pos, end) + 1
            pos = end
            continue
        kind, length = _token_at(text, pos)
        yield Token(kind, text[pos:pos + length], pos, line, pos - line_start + 1)
        pos += length


def _token_at(text: str, pos: int) -> tuple[str, int]:
    for kind, pattern in (("number", _NUMBER), ("identifier", _IDENTIFIER)):
        m = pattern.match(text, pos)
        if m:
            return kind, m.end() - pos
    for op in _OPERATORS:
        if text.startswith(op, pos):
            return "operator", len(op)
    return "other", 1


# --------------------------------------------------------------------------- mutants

SWAPS = {
    "+": "-", "-": "+", "*": "/", "/": "*",
    "+=": "-=", "-=": "+=", "*=": "/=", "/=": "*=",
    "<": "<=", "<=": "<", ">": ">=", ">=": ">",
    "==": "!=", "!=": "==", "&&": "||", "||": "&&",
}
# after these, a "-" or "+" is a binary operator; after anything else it is unary
_OPERAND_END_OPERATORS = {")", "]", "++", "--"}
_NOT_OPERANDS = {"return", "case"}


@dataclass(frozen=True)
class Mutant:
    index: int
    line: int
    column: int
    offset: int
    original: str
    replacement: str
    kind: str  # "operator", "constant", "unary_minus"

    def apply(self, text: str) -> str:
        assert text[self.offset:self.offset + len(self.original)] == self.original
        return text[:self.offset] + self.replacement + text[self.offset + len(self.original):]

    def describe(self) -> str:
        after = self.replacement if self.replacement else "(nothing)"
        return f"{self.line}:{self.column} {self.kind}: {self.original} -> {after}"


def _is_binary(previous: Token | None) -> bool:
    if previous is None:
        return False
    if previous.kind == "number":
        return True
    if previous.kind == "identifier":
        return previous.text not in _NOT_OPERANDS
    return previous.text in _OPERAND_END_OPERATORS


def mutated_constant(literal: str) -> str | None:
    """0 -> 1, 1 -> 0, any other float halved; None for an integer literal."""
    m = _FLOAT.match(literal)
    if m is None:
        return None
    value = float(m.group("value"))
    new = 1.0 if value == 0.0 else 0.0 if value == 1.0 else value / 2.0
    text = repr(new)
    if "." not in text and "e" not in text:
        text += ".0"
    return text + (m.group("suffix") or "")


def mutants(text: str) -> list[Mutant]:
    found: list[tuple[Token, str, str]] = []
    previous: Token | None = None
    for tok in tokens(text):
        if tok.kind == "number":
            new = mutated_constant(tok.text)
            if new is not None:
                found.append((tok, new, "constant"))
        elif tok.kind == "operator" and tok.text in SWAPS:
            binary = _is_binary(previous)
            if tok.text in ("+", "-") and not binary:
                if tok.text == "-":
                    found.append((tok, "", "unary_minus"))
            else:
                found.append((tok, SWAPS[tok.text], "operator"))
        previous = tok
    return [Mutant(i, t.line, t.column, t.offset, t.text, new, kind)
            for i, (t, new, kind) in enumerate(found)]


def sample(all_mutants: list[Mutant], count: int | None, seed: int) -> list[Mutant]:
    if count is None or count >= len(all_mutants):
        return all_mutants
    chosen = random.Random(seed).sample(all_mutants, count)
    return sorted(chosen, key=lambda m: m.index)


# --------------------------------------------------------------------------- shaders

_INCLUDE = re.compile(r'^[ \t]*#[ \t]*include[ \t]*[<"](?P<name>[^">]+)[">]', re.MULTILINE)


def includes_of(path: Path, shader_root: Path) -> set[Path]:
    """Files ``path`` includes, directly or not (as glslc resolves them: beside the
    including file first, then shaders/common)."""
    seen: set[Path] = set()
    pending = [path]
    while pending:
        current = pending.pop()
        try:
            text = current.read_text(encoding="utf-8", errors="replace")
        except OSError:
            continue
        for m in _INCLUDE.finditer(text):
            for folder in (current.parent, shader_root / "common"):
                candidate = (folder / m.group("name")).resolve()
                if candidate.is_file():
                    if candidate not in seen:
                        seen.add(candidate)
                        pending.append(candidate)
                    break
    return seen


def consumers_of(target: Path, shader_root: Path) -> list[Path]:
    """Compilable shaders (a stage suffix) under ``shader_root`` that include ``target``,
    ``target`` itself if it is one."""
    target = target.resolve()
    found = []
    for path in sorted(shader_root.rglob("*")):
        if path.suffix not in STAGE_OF_SUFFIX or not path.is_file():
            continue
        if path.resolve() == target or target in includes_of(path, shader_root):
            found.append(path)
    return found


_UNDECLARED = re.compile(r"'(?P<name>[A-Za-z_]\w*)' : undeclared identifier")


def compile_spirv(glslc: str, shader: Path, shader_root: Path,
                  defines: Sequence[str] = ()) -> tuple[bytes | None, str]:
    """(optimized SPIR-V as himalaya/rhi/shaders.py builds it, or None when glslc rejects
    the source; glslc's messages)."""
    with tempfile.TemporaryDirectory(prefix="mutate-glsl-") as tmp:
        out = Path(tmp) / "out.spv"
        cmd = [glslc, "--target-env=vulkan1.3", "-O",
               f"-fshader-stage={STAGE_OF_SUFFIX[shader.suffix]}",
               f"-I{shader_root / 'common'}", "-o", str(out)]
        cmd += [f"-D{name}=0" for name in defines]
        if b"#version" not in shader.read_bytes():
            cmd.append("-std=460")
        cmd.append(str(shader))
        proc = subprocess.run(cmd, capture_output=True, cwd=shader_root)
        log = proc.stderr.decode(errors="replace")
        return (out.read_bytes() if proc.returncode == 0 else None), log


@dataclass(frozen=True)
class Consumer:
    path: Path
    defines: tuple[str, ...]  # macros the renderer passes at run time, defined as 0 here
    spirv: bytes  # unmutated


def baseline_consumers(glslc: str, target: Path, shader_root: Path) -> list[Consumer]:
    """The consumers of ``target`` that compile unmutated. A macro the renderer defines at
    run time (a binding number, say) is defined as 0 when glslc names it undeclared, so
    that shaders such as pt/pt.rgen are checked too."""
    found = []
    for path in consumers_of(target, shader_root):
        defines: list[str] = []
        for _ in range(8):
            spirv, log = compile_spirv(glslc, path, shader_root, defines)
            if spirv is not None:
                found.append(Consumer(path, tuple(defines), spirv))
                break
            missing = sorted(set(_UNDECLARED.findall(log)) - set(defines))
            if not missing:
                break
            defines += missing
    return found


# --------------------------------------------------------------------------- running


@dataclass
class Result:
    file: str
    index: int
    line: int
    column: int
    kind: str
    original: str
    replacement: str
    status: str  # "killed", "survived", "timeout", "invalid", "error"; "compiled" (no tests)
    spirv_identical: bool | None
    duration_s: float
    detail: str = ""


@dataclass
class FileReport:
    file: str
    tests: list[str]
    generated: int
    results: list[Result] = field(default_factory=list)

    def counts(self) -> dict[str, int]:
        out = {s: 0 for s in ("killed", "timeout", "survived", "invalid", "error")}
        out.update({"compiled": 0} if any(r.status == "compiled" for r in self.results) else {})
        for r in self.results:
            out[r.status] += 1
        return out


def mapped_tests(relative: str, override: Sequence[str] | None) -> list[str]:
    if override:
        return list(override)
    for pattern, paths in TEST_MAP:
        if fnmatch.fnmatch(relative, pattern):
            return list(paths)
    raise SystemExit(f"no tests are mapped to {relative}: pass --tests")


class Runner:
    """Runs one file's tests in ``root`` with the environment pointing at that tree."""

    def __init__(self, root: Path, python: str, timeout_s: float | None) -> None:
        self.root = root
        self.python = python
        self.timeout_s = timeout_s
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(
            [str(root), *filter(None, [env.get("PYTHONPATH")])])
        env["HIMALAYA_SHADER_DIR"] = str(root / "shaders")
        env["PYTHONDONTWRITEBYTECODE"] = "1"
        assets = REPO.parent / "shared" / "assets"
        if "HIMALAYA_ASSETS" not in env and assets.is_dir():
            env["HIMALAYA_ASSETS"] = str(assets)
        if not env.get("XDG_RUNTIME_DIR"):
            runtime = Path(tempfile.gettempdir()) / f"himalaya-runtime-{os.getuid()}"
            runtime.mkdir(mode=0o700, exist_ok=True)
            env["XDG_RUNTIME_DIR"] = str(runtime)
        self.env = env

    def run(self, tests: Sequence[str], timeout_s: float | None) -> tuple[str, float, str]:
        """("passed" | "failed" | "timeout" | "error", seconds, last output lines)."""
        cmd = [self.python, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *tests]
        start = time.monotonic()
        proc = subprocess.Popen(cmd, cwd=self.root, env=self.env, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, start_new_session=True)
        try:
            out, _ = proc.communicate(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            _kill_group(proc)
            return "timeout", time.monotonic() - start, ""
        except BaseException:
            _kill_group(proc)
            raise
        seconds = time.monotonic() - start
        tail = "\n".join(out.decode(errors="replace").strip().splitlines()[-3:])
        # pytest: 0 all passed, 1 some test failed; 2-5 interrupted, internal, usage, none
        status = {0: "passed", 1: "failed"}.get(proc.returncode, "error")
        return status, seconds, tail


def _kill_group(proc: subprocess.Popen[bytes]) -> None:
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()


class MutatedFile:
    """Writes mutants into ``path`` and always puts the original bytes back."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.backup = path.with_name(path.name + BACKUP_SUFFIX)
        restore_stale_backup(path)
        self.original = path.read_bytes()

    def __enter__(self) -> MutatedFile:
        self.backup.write_bytes(self.original)
        return self

    def write(self, text: str) -> None:
        self.path.write_bytes(text.encode("utf-8"))

    def restore(self) -> None:
        self.path.write_bytes(self.original)

    def __exit__(self, *exc: object) -> None:
        self.restore()
        self.backup.unlink(missing_ok=True)


def restore_stale_backup(path: Path) -> bool:
    """A backup beside ``path`` means a run was killed with a mutant in place."""
    backup = path.with_name(path.name + BACKUP_SUFFIX)
    if not backup.exists():
        return False
    path.write_bytes(backup.read_bytes())
    backup.unlink()
    print(f"restored {path} from a backup a killed run left", file=sys.stderr)
    return True


def mutate_file(
    root: Path, relative: str, selected: list[Mutant], generated: int, tests: list[str],
    runner: Runner, glslc: str | None, progress: bool = True, compile_only: bool = False,
) -> FileReport:
    path = root / relative
    shader_root = root / "shaders"
    report = FileReport(relative, tests, generated)
    checked = baseline_consumers(glslc, path, shader_root) if glslc else []
    seconds = 0.0
    if not compile_only:
        status, seconds, tail = runner.run(tests, runner.timeout_s)
        if status != "passed":
            raise SystemExit(f"the tests of {relative} fail unmutated ({status}):\n{tail}")
    timeout_s = runner.timeout_s or max(60.0, 3.0 * seconds)
    if progress:
        print(f"{relative}: {len(selected)} of {generated} mutants, tests {' '.join(tests)} "
              f"({seconds:.1f} s unmutated, {len(checked)} consumers compiled)", flush=True)
    with MutatedFile(path) as mutated:
        text = mutated.original.decode("utf-8")
        for m in selected:
            mutated.write(m.apply(text))
            try:
                result = _judge(m, relative, tests, runner, glslc, shader_root, checked,
                                timeout_s, compile_only)
            finally:
                mutated.restore()
            report.results.append(result)
            if progress:
                print(f"  [{len(report.results)}/{len(selected)}] {m.describe()}: "
                      f"{result.status} ({result.duration_s:.1f} s)", flush=True)
    return report


def _judge(m: Mutant, relative: str, tests: list[str], runner: Runner, glslc: str | None,
           shader_root: Path, checked: list[Consumer], timeout_s: float,
           compile_only: bool) -> Result:
    start = time.monotonic()
    identical: bool | None = None
    if glslc and checked:
        spirv = [compile_spirv(glslc, c.path, shader_root, c.defines)[0] for c in checked]
        broken = [c for c, s in zip(checked, spirv, strict=True) if s is None]
        if broken:
            return _result(m, relative, "invalid", None, time.monotonic() - start,
                           f"does not compile: {broken[0].path.relative_to(shader_root)}")
        identical = all(s == c.spirv for c, s in zip(checked, spirv, strict=True))
    if compile_only:
        return _result(m, relative, "compiled", identical, time.monotonic() - start, "")
    status, _seconds, tail = runner.run(tests, timeout_s)
    verdict = {"passed": "survived", "failed": "killed"}.get(status, status)
    return _result(m, relative, verdict, identical, time.monotonic() - start,
                   tail if verdict != "survived" else "")


def _result(m: Mutant, relative: str, status: str, identical: bool | None, seconds: float,
            detail: str) -> Result:
    return Result(relative, m.index, m.line, m.column, m.kind, m.original, m.replacement,
                  status, identical, round(seconds, 2), detail)


def score(counts: dict[str, int]) -> str:
    caught = counts["killed"] + counts["timeout"]
    judged = caught + counts["survived"]
    percent = f"{100.0 * caught / judged:.0f}%" if judged else "n/a"
    return (f"{caught}/{judged} killed ({percent}); {counts['survived']} survived, "
            f"{counts['invalid']} invalid, {counts['error']} errors")


# --------------------------------------------------------------------------- tree


def snapshot(source: Path, destination: Path) -> None:
    """Copy the files git sees in ``source`` (tracked and untracked, not ignored) to
    ``destination``; caches, .venv and .git stay behind."""
    listed = subprocess.run(
        ["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
        cwd=source, capture_output=True, check=True).stdout.decode().split("\0")
    for name in filter(None, listed):
        src = source / name
        if not src.is_file():
            continue  # deleted in the work tree
        dst = destination / name
        dst.parent.mkdir(parents=True, exist_ok=True)
        if dst.exists() and dst.stat().st_mtime_ns == src.stat().st_mtime_ns \
                and dst.stat().st_size == src.stat().st_size:
            continue
        shutil.copy2(src, dst)


def selected_files(root: Path, patterns: Sequence[str]) -> list[str]:
    files: list[str] = []
    for pattern in patterns:
        matches = sorted(p for p in root.glob(pattern) if p.is_file())
        if not matches:
            raise SystemExit(f"no file matches {pattern} under {root}")
        files += [p.relative_to(root).as_posix() for p in matches
                  if not p.name.endswith(BACKUP_SUFFIX)]
    return list(dict.fromkeys(files))


def _raise_on_sigterm(signum: int, frame: FrameType | None) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--file", action="append", help="shader (or glob) relative to the root; "
                    "repeatable; default: shaders/common and shaders/pt")
    ap.add_argument("--root", type=Path, default=REPO, help="tree to mutate (default: this "
                    "checkout)")
    ap.add_argument("--snapshot", type=Path, metavar="DIR",
                    help="copy this checkout to DIR first and mutate there (sets --root)")
    ap.add_argument("--tests", nargs="+", help="test paths for every file (default: TEST_MAP)")
    ap.add_argument("--max-mutants", type=int, help="a random sample of N mutants per file")
    ap.add_argument("--seed", type=int, default=0, help="seed of the sample (default 0)")
    ap.add_argument("--only", type=lambda v: {int(i) for i in v.split(",")}, metavar="I,J",
                    help="only the mutants of these indices (as --list numbers them)")
    ap.add_argument("--timeout", type=float, help="seconds per mutant (default: three times "
                    "the unmutated run, at least 60)")
    ap.add_argument("--list", action="store_true", help="print the mutants, run nothing")
    ap.add_argument("--out", type=Path, help="write every result to this JSON file")
    ap.add_argument("--python", default=sys.executable, help="interpreter that runs pytest")
    ap.add_argument("--no-compile-check", action="store_true",
                    help="skip glslc (no invalid or spirv_identical verdicts)")
    ap.add_argument("--compile-only", action="store_true",
                    help="only compile each mutant: invalid, or compiled with spirv_identical "
                         "telling whether any consumer's SPIR-V changes (no tests run)")
    return ap.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    root = args.root.resolve()
    if args.snapshot is not None:
        snapshot(REPO, args.snapshot)
        root = args.snapshot.resolve()
    files = selected_files(root, args.file or DEFAULT_FILES)
    for relative in files:
        restore_stale_backup(root / relative)
    plan = []
    for relative in files:
        every = mutants((root / relative).read_text(encoding="utf-8"))
        chosen = [m for m in every if args.only is None or m.index in args.only]
        plan.append((relative, every, sample(chosen, args.max_mutants, args.seed)))
    if args.list:
        for relative, every, chosen in plan:
            print(f"{relative}: {len(chosen)} of {len(every)} mutants")
            for m in chosen:
                print(f"  #{m.index} {m.describe()}")
        return 0
    glslc = None if args.no_compile_check else shutil.which("glslc")
    runner = Runner(root, args.python, args.timeout)
    previous = signal.signal(signal.SIGTERM, _raise_on_sigterm)
    reports: list[FileReport] = []
    try:
        for relative, every, chosen in plan:
            reports.append(mutate_file(root, relative, chosen, len(every),
                                       mapped_tests(relative, args.tests), runner, glslc,
                                       compile_only=args.compile_only))
    finally:
        signal.signal(signal.SIGTERM, previous)
        if args.out is not None:
            write_results(args.out, root, reports)
    for report in reports:
        counts = report.counts()
        if args.compile_only:
            same = sum(1 for r in report.results if r.spirv_identical)
            print(f"{report.file}: {counts.get('compiled', 0)} compiled ({same} with the "
                  f"SPIR-V of every consumer unchanged), {counts['invalid']} invalid")
            continue
        print(f"{report.file}: {score(counts)}")
        for r in report.results:
            if r.status == "survived":
                same = " (SPIR-V identical)" if r.spirv_identical else ""
                print(f"  survived #{r.index} {r.line}:{r.column} {r.original} -> "
                      f"{r.replacement or '(nothing)'}{same}")
    return 0


def write_results(out: Path, root: Path, reports: list[FileReport]) -> None:
    data = {
        "root": str(root),
        "files": [{"file": r.file, "tests": r.tests, "generated": r.generated,
                   "counts": r.counts(), "results": [asdict(x) for x in r.results]}
                  for r in reports],
    }
    out.write_text(json.dumps(data, indent=1) + "\n")


if __name__ == "__main__":
    sys.exit(main())
