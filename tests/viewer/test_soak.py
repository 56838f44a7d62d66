"""`himalaya bench soak`, short: a viewer in a real window (Xvfb) with validation goes
through resizes, pipeline switches, live reloads and parameter changes, and comes back
with exactly the Vulkan objects it had."""

from __future__ import annotations

import json

from himalaya.app.cli import main


def test_a_short_soak_returns_every_object_and_keeps_memory_flat(xvfb, capsys, monkeypatch):
    monkeypatch.setenv("HIMALAYA_VALIDATION", "1")
    code = main(["bench", "soak", "--frames", "60", "--every", "10", "--size", "64x48",
                 "--format", "json"])
    result = json.loads(capsys.readouterr().out)
    assert result["failures"] == [] and code == 0
    assert result["frames"] >= 60 and result["events"] >= 5
    assert set(result["event_ms_max"]) == {"resize", "switch", "reload", "param"}
    metrics = result["metrics"]
    counts = {m: v for m, v in metrics.items() if m.startswith(("vk.", "rhi."))}
    assert counts["vk.Image"]["baseline"] > 0 and counts["vk.Pipeline"]["baseline"] > 0
    assert counts["vk.AccelerationStructureKHR"]["baseline"] > 0  # the path tracer ran
    assert {m: v["end"] for m, v in counts.items()} == {m: v["baseline"] for m, v in
                                                        counts.items()}
    for m in ("gpu.bytes_in_use", "gpu.allocations"):
        assert metrics[m]["end"] == metrics[m]["baseline"], m
    assert metrics["host.rss_bytes"]["delta"] < 96 * 1024 * 1024
    assert result["vk_objects_after_close"] == {} and result["validation_messages"] == 0
    assert result["census_errors"] == []
