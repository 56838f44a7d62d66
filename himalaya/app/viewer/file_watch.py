"""Watches pipeline files and shaders (watchdog) and hands the render loop the paths that
changed. Events arrive on watchdog's thread; the loop takes them between frames, after
they have been quiet for a moment (editors write a file in several steps)."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterable
from pathlib import Path

from watchdog.events import FileSystemEvent, FileSystemEventHandler
from watchdog.observers import Observer

SETTLE_S = 0.05


class _Collector(FileSystemEventHandler):
    def __init__(self, watch: FileWatch) -> None:
        self.watch = watch

    def on_any_event(self, event: FileSystemEvent) -> None:
        if event.is_directory or event.event_type not in ("modified", "created", "moved"):
            return
        path = getattr(event, "dest_path", "") or event.src_path
        self.watch._add(Path(str(path)))


class FileWatch:
    def __init__(self, folders: Iterable[Path]) -> None:
        self._lock = threading.Lock()
        self._changed: set[Path] = set()
        self._last = 0.0
        self._observer = Observer()
        handler = _Collector(self)
        for folder in dict.fromkeys(Path(f).resolve() for f in folders):
            if folder.is_dir():
                self._observer.schedule(handler, str(folder), recursive=True)
        self._observer.daemon = True
        self._observer.start()

    def _add(self, path: Path) -> None:
        with self._lock:
            self._changed.add(path.resolve())
            self._last = time.monotonic()

    def take(self) -> set[Path]:
        """The files changed since the last call, once no event came for SETTLE_S."""
        with self._lock:
            if not self._changed or time.monotonic() - self._last < SETTLE_S:
                return set()
            out, self._changed = self._changed, set()
            return out

    def close(self) -> None:
        self._observer.stop()
        self._observer.join(timeout=2.0)
