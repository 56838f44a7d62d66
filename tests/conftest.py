"""Test-wide environment: keep caches inside the repo and give Vulkan a runtime dir."""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

# Imported before any test module, so Vulkan and the caches see these from the start.
if not os.environ.get("XDG_RUNTIME_DIR"):
    runtime = Path(tempfile.gettempdir()) / f"himalaya-xdg-{os.getuid()}"
    runtime.mkdir(mode=0o700, exist_ok=True)
    os.environ["XDG_RUNTIME_DIR"] = str(runtime)
os.environ["XDG_CACHE_HOME"] = str(REPO / ".pytest_cache" / "xdg")

if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

# GPU fixtures (vk_ctx, the validation guard) serve every test folder.
pytest_plugins = ["tests.gpu_fixtures"]


def _assets_root() -> Path:
    return Path(os.environ.get("HIMALAYA_ASSETS", REPO.parent / "shared" / "assets"))


import pytest  # noqa: E402


@pytest.fixture(scope="session")
def assets() -> Path:
    """../shared/assets (or $HIMALAYA_ASSETS); tests that need it skip when it is absent."""
    root = _assets_root()
    if not root.is_dir():
        pytest.skip(f"test assets not found at {root} (set HIMALAYA_ASSETS)")
    return root
