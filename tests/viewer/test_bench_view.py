"""`himalaya bench view` in a real window (Xvfb): its JSON keys."""

from __future__ import annotations

import importlib.util
import json

from himalaya.app.cli import main


def test_bench_view_reports_host_time_reload_and_switch_latency(xvfb, capsys, monkeypatch):
    monkeypatch.setenv("HIMALAYA_VALIDATION", "1")
    code = main(["bench", "view", "--size", "96x64", "--frames", "4", "--edits", "1",
                 "--format", "json"])
    result = json.loads(capsys.readouterr().out)
    assert code == 0 and (result["width"], result["height"]) == (96, 64)
    for key in ("host_ms_panels", "host_ms_no_panels", "recompile_ms", "raster_to_pt_ms",
                "pt_to_raster_ms"):
        assert result[key] > 0, key
    assert len(result["edit_to_screen_ms"]) == 1 and "viewer_ui" in result["gpu_ms"]
    if importlib.util.find_spec("pyoidn") is not None:
        assert result["denoise_frames"] >= 1
        assert 0 < result["denoise_monitor_ms_max"] < result["denoise_to_screen_ms"]


def test_bench_view_without_a_display_says_so(capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["bench", "view", "--size", "32x32"]) == 2
    assert "no display" in capsys.readouterr().err
