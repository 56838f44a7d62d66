"""Pass registry: a decorator, plus plugins found through the `himalaya.passes` entry points."""

from __future__ import annotations

import importlib
import logging
from collections.abc import Callable
from importlib.metadata import entry_points

from himalaya.graph.pass_api import Pass

log = logging.getLogger(__name__)
ENTRY_POINT_GROUP = "himalaya.passes"


class PassRegistry:
    def __init__(self) -> None:
        self._types: dict[str, type[Pass]] = {}
        self._plugins_loaded = False

    def register(self, type_name: str, cls: type[Pass]) -> type[Pass]:
        existing = self._types.get(type_name)
        if existing is not None and existing is not cls:
            raise ValueError(
                f"pass type '{type_name}' is registered twice: "
                f"{existing.__module__}.{existing.__qualname__} and "
                f"{cls.__module__}.{cls.__qualname__}"
            )
        cls.type_name = type_name
        self._types[type_name] = cls
        return cls

    def load_plugins(self) -> None:
        if self._plugins_loaded:
            return
        self._plugins_loaded = True
        for ep in entry_points(group=ENTRY_POINT_GROUP):
            try:
                module = ep.load()
                if isinstance(module, type(importlib)):
                    log.debug("loaded pass plugins from %s", module.__name__)
            except Exception as exc:  # a broken third-party plugin must not hide the others
                log.error("pass plugin entry point '%s' failed to load: %s", ep.name, exc)

    def get(self, type_name: str) -> type[Pass] | None:
        if type_name not in self._types:
            self.load_plugins()
        return self._types.get(type_name)

    def names(self) -> list[str]:
        self.load_plugins()
        return sorted(self._types)


REGISTRY = PassRegistry()


def register_pass(type_name: str) -> Callable[[type[Pass]], type[Pass]]:
    def deco(cls: type[Pass]) -> type[Pass]:
        return REGISTRY.register(type_name, cls)

    return deco
