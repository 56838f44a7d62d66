"""`himalaya bake` of the scene on screen, run in the background (the viewer's bake
button): a process of its own, with its own GPU context, writing where the renderer looks
for the scene's bake ($XDG_CACHE_HOME/himalaya/bake/<content hash>), so that when it ends
``Renderer.reload_bake`` finds it. Its output is kept in a log beside the bake folder,
whose last line (the progress bar's) the viewer shows."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path
from typing import Literal

State = Literal["running", "done", "failed", "cancelled"]


class BackgroundBake:
    def __init__(self, scene: str | Path | None, env: str | Path | None, out: Path,
                 extra: tuple[str, ...] = ()) -> None:
        """``scene``: the glTF file (None: the built-in scene); ``env`` as the render's
        (None: no environment); ``extra``: more `himalaya bake` arguments."""
        self.out = Path(out)
        self.log_path = self.out.parent / f".{self.out.name}.log"
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        argv = [sys.executable, "-m", "himalaya.app.cli", "bake",
                *([str(scene)] if scene is not None else []),
                "--env", "none" if env is None else str(env), "--out", str(self.out), *extra]
        self._log = open(self.log_path, "wb")  # noqa: SIM115 (closed when it ends)
        self._cancelled = False
        self.process = subprocess.Popen(argv, stdout=self._log, stderr=subprocess.STDOUT,
                                        stdin=subprocess.DEVNULL)

    def state(self) -> State:
        code = self.process.poll()
        if code is None:
            return "running"
        self._log.close()
        if self._cancelled:
            return "cancelled"
        return "done" if code == 0 else "failed"

    def last_line(self) -> str:
        """The newest line of its output (a progress bar redraws with carriage returns)."""
        try:
            data = self.log_path.read_bytes()[-4096:]
        except OSError:
            return ""
        lines = [line.strip() for line in data.replace(b"\r", b"\n").split(b"\n")]
        text = next((line for line in reversed(lines) if line), b"")
        return text.decode("utf-8", "replace")

    def cancel(self) -> None:
        """Stop it as Ctrl-C would: its accumulation stays in a checkpoint."""
        if self.process.poll() is None:
            self._cancelled = True
            self.process.send_signal(signal.SIGINT if os.name == "posix" else signal.SIGTERM)

    def wait(self, timeout: float | None = None) -> State:
        self.process.wait(timeout)
        return self.state()
