"""Generation-counted handles and the slot table that resolves them.

A handle is (slot index, generation). Destroying a resource bumps its slot's
generation, so every handle to it goes stale at once, whether or not the slot is
reused later. Pure Python: importable without a Vulkan loader.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass
from typing import Generic, TypeVar


@dataclass(frozen=True, slots=True)
class ImageHandle:
    index: int
    generation: int


@dataclass(frozen=True, slots=True)
class BufferHandle:
    index: int
    generation: int


class StaleHandleError(LookupError):
    """A handle whose resource was destroyed (its slot may since hold another one)."""


T = TypeVar("T")
H = TypeVar("H", ImageHandle, BufferHandle)

# Names of destroyed resources, so a stale-handle error can say what the handle meant.
_GRAVEYARD_SIZE = 4096


class SlotTable(Generic[H, T]):
    def __init__(self, kind: str, handle_type: type[H]) -> None:
        self.kind = kind
        self.handle_type = handle_type
        self.objects: list[T | None] = []
        self.generations: list[int] = []
        self.names: list[str] = []
        self.free: list[int] = []
        self.live = 0
        self._graveyard: OrderedDict[tuple[int, int], str] = OrderedDict()

    def insert(self, obj: T, name: str) -> H:
        if self.free:
            index = self.free.pop()
            self.objects[index] = obj
            self.names[index] = name
        else:
            index = len(self.objects)
            self.objects.append(obj)
            self.generations.append(1)
            self.names.append(name)
        self.live += 1
        return self.handle_type(index, self.generations[index])

    def get(self, handle: H) -> T:
        index = handle.index
        if index < len(self.objects) and self.generations[index] == handle.generation:
            obj = self.objects[index]
            if obj is not None:
                return obj
        raise self._stale(handle)

    def remove(self, handle: H) -> T:
        obj = self.get(handle)
        index = handle.index
        self._graveyard[(index, handle.generation)] = self.names[index]
        if len(self._graveyard) > _GRAVEYARD_SIZE:
            self._graveyard.popitem(last=False)
        self.objects[index] = None
        self.generations[index] += 1
        self.free.append(index)
        self.live -= 1
        return obj

    def items(self) -> list[tuple[H, T]]:
        return [
            (self.handle_type(i, self.generations[i]), obj)
            for i, obj in enumerate(self.objects)
            if obj is not None
        ]

    def _stale(self, handle: H) -> StaleHandleError:
        index = handle.index
        if index >= len(self.objects) or handle.generation <= 0:
            return StaleHandleError(f"invalid {self.kind} handle {handle}: no such slot")
        name = self._graveyard.get((index, handle.generation), "<unknown>")
        current = self.generations[index]
        if self.objects[index] is not None:
            now = f"slot {index} now holds '{self.names[index]}' at generation {current}"
        else:
            now = f"slot {index} is free at generation {current}"
        return StaleHandleError(
            f"stale {self.kind} handle to '{name}' (destroyed): handle generation "
            f"{handle.generation}, {now}"
        )
