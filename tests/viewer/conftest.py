"""A virtual X display (Xvfb) for the window tests, and validated viewers on it."""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

REPO = Path(__file__).resolve().parents[2]


def _free_display() -> int:
    for n in range(90, 190):
        if not Path(f"/tmp/.X11-unix/X{n}").exists() and not Path(f"/tmp/.X{n}-lock").exists():
            return n
    raise RuntimeError("no free X display number")


@pytest.fixture(scope="session")
def xvfb() -> Iterator[str]:
    """DISPLAY of a private Xvfb server, set for the whole session."""
    if shutil.which("Xvfb") is None:
        pytest.skip("Xvfb is not installed (make setup installs it)")
    n = _free_display()
    # -noreset: by default Xvfb resets itself when its last client disconnects, and a
    # viewer opened during that reset cannot connect (each test closes its viewer, so the
    # next one would race the reset)
    proc = subprocess.Popen(["Xvfb", f":{n}", "-screen", "0", "1024x768x24", "-nolisten", "tcp",
                             "-noreset"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 10
    while not Path(f"/tmp/.X11-unix/X{n}").exists():
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            pytest.skip("Xvfb did not start")
        time.sleep(0.05)
    old = os.environ.get("DISPLAY")
    os.environ["DISPLAY"] = f":{n}"
    yield f":{n}"
    if old is None:
        os.environ.pop("DISPLAY", None)
    else:
        os.environ["DISPLAY"] = old
    proc.terminate()
    proc.wait(timeout=10)


@pytest.fixture
def pipelines(tmp_path: Path) -> Path:
    """A private copy of pipelines/ the test may edit (live reload watches it)."""
    dest = tmp_path / "pipelines"
    shutil.copytree(REPO / "pipelines", dest)
    return dest


@pytest.fixture
def make_viewer(xvfb: str) -> Iterator[Callable[..., Any]]:
    """Viewers on the Xvfb display, with validation (320x240, no live reload unless
    asked). Any validation message, or a panel that raised, fails the test."""
    from himalaya.app.viewer.app import Viewer, ViewerOptions

    made: list[Any] = []

    def make(**kw: Any) -> Any:
        kw.setdefault("size", (320, 240))
        kw.setdefault("env_size", 64)
        kw.setdefault("watch", False)
        viewer = Viewer(ViewerOptions(validation=True, **kw))
        made.append(viewer)
        return viewer

    yield make
    for viewer in made:
        panel_error = viewer.session.errors.get("ui")
        messages = list(viewer.ctx.validation.messages)
        viewer.close()
        messages += viewer.ctx.validation.messages[len(messages):]
        assert not messages, "validation messages:\n" + "\n".join(messages)
        assert panel_error is None, panel_error.text
