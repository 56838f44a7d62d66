"""The one error a glTF load raises, and helpers that make every failure name its element."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import TypeVar

T = TypeVar("T")


class SceneError(ValueError):
    """A scene file that cannot be loaded. The message names the file and the element."""


def label(kind: str, index: int, name: str | None = None) -> str:
    """How messages name an element: ``mesh 3 'Cube'`` (the name only when the file has one)."""
    return f"{kind} {index} '{name}'" if name else f"{kind} {index}"


def lookup(items: Sequence[T] | None, index: object, kind: str, owner: str, field: str) -> T:
    """``items[index]``, or an error saying that ``owner.field`` points at nothing."""
    items = items or []
    if not isinstance(index, int) or isinstance(index, bool) or not 0 <= index < len(items):
        raise SceneError(f"{owner}: {field} refers to {kind} {index}, which does not exist")
    return items[index]


@contextmanager
def element(what: str) -> Iterator[None]:
    """Turn the stray exceptions a malformed JSON value provokes into a SceneError naming
    ``what``, so a bad file never surfaces as a bare KeyError or TypeError."""
    try:
        yield
    except SceneError:
        raise
    except (KeyError, IndexError, TypeError, ValueError, AttributeError, OverflowError) as exc:
        raise SceneError(f"{what}: malformed ({type(exc).__name__}: {exc})") from exc
