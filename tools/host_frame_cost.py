"""The executor's own host work per replayed frame, without the submit and the slot wait.

On lavapipe a frame's host time is mostly vkQueueSubmit, and the emulated GPU's threads
run beside the measurement on the same cores, so `himalaya bench frame` swings by tens of
percent between runs. This leaves the driver out: it times `render_frame()` with the
submission and the wait for a free frame slot replaced by no-ops, on the default scene.

    python tools/host_frame_cost.py            # this tree
    PYTHONPATH=/path/to/other/tree python tools/host_frame_cost.py   # another one
"""

from __future__ import annotations

import argparse
import statistics
import time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=2000, help="frames per run")
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args()

    from himalaya.app.renderer import Renderer

    with Renderer(None, size=(32, 24), env_size=32) as r:
        ex = r.executor
        for _ in range(20):
            ex.render_frame()
        r.ctx.wait_idle()
        ex._submitter.submit = lambda *a, **k: None  # type: ignore[method-assign]
        ex._submitter.wait_slot = lambda *a, **k: None  # type: ignore[method-assign]
        medians = []
        for _ in range(args.runs):
            times = []
            for _ in range(args.frames):
                t = time.perf_counter()
                ex.render_frame()
                times.append(time.perf_counter() - t)
            medians.append(statistics.median(times) * 1e6)
    print("host µs per frame without the submit, median of each run:",
          ", ".join(f"{m:.1f}" for m in medians))


if __name__ == "__main__":
    main()
