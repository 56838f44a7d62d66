"""Regenerates the image references of tests/raster (look at them before committing).

    XDG_RUNTIME_DIR=/tmp/xdg .venv/bin/python tools/make_references.py
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from PIL import Image

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def main() -> None:
    from himalaya.app.renderer import Renderer
    from tests.raster.test_raster_render import REFERENCE_SCENES, REFERENCES

    assets = Path(os.environ.get("HIMALAYA_ASSETS", REPO.parent / "shared" / "assets"))
    REFERENCES.mkdir(exist_ok=True)
    for name, model in sorted(REFERENCE_SCENES.items()):
        scene = None if model is None else assets / "gltf" / model
        # bake none: a bake in the cache of this machine must not decide the reference
        with Renderer(scene, size=(128, 96), env_size=32, bake="none") as r:
            image = r.render(2)
        Image.fromarray(image[..., :3]).save(REFERENCES / f"{name}.png")
        print(f"wrote {REFERENCES / name}.png")


if __name__ == "__main__":
    main()
