"""Subresource ranges of graph images: mips and array layers (cube faces are layers).

A pipeline file narrows a wiring with ``@``: ``bloom@mip2``, ``bloom@mips1-3`` (inclusive),
``bloom@mips2-`` (to the last), ``probe@face3``, ``atlas@layers0-3``, or both, separated
by a comma: ``probe@mip1,face2``. A pass's slot may narrow it further (``Slot.mips``),
relative to what the file wired.

The compiler splits each image into *atoms*, the coarsest pieces that no use cuts, follows
each atom through the frame on its own and merges the barriers of neighbouring atoms back
into one range where they agree. An image used only whole is one atom, as before.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

# (base, count); count None: to the last
Span = tuple[int, int | None]

_PART = re.compile(r"^(mip|mips|layer|layers|face|faces)(\d+)(?:(-)(\d*))?$")


@dataclass(frozen=True)
class Selection:
    """A requested range, before the image's mip and layer counts are known."""

    mips: Span | None = None
    layers: Span | None = None

    @property
    def whole(self) -> bool:
        return self.mips is None and self.layers is None

    def within(self, inner: Selection) -> Selection:
        """``inner`` (a slot's range) taken relative to this one (the file's)."""
        return Selection(_compose(self.mips, inner.mips), _compose(self.layers, inner.layers))

    def describe(self) -> str:
        parts = []
        for name, span in (("mips", self.mips), ("layers", self.layers)):
            if span is not None:
                base, count = span
                parts.append(f"{name}{base}-" + ("" if count is None else str(base + count - 1)))
        return ",".join(parts)


def _compose(outer: Span | None, inner: Span | None) -> Span | None:
    if inner is None:
        return outer
    if outer is None:
        return inner
    base = outer[0] + inner[0]
    if inner[1] is not None:
        return (base, inner[1])
    if outer[1] is None:
        return (base, None)
    return (base, outer[1] - inner[0])


@dataclass(frozen=True, order=True)
class Subrange:
    """A concrete range: mips ``mip`` .. ``mip + mips - 1``, layers likewise."""

    mip: int
    mips: int
    layer: int
    layers: int

    @property
    def mip_end(self) -> int:
        return self.mip + self.mips

    @property
    def layer_end(self) -> int:
        return self.layer + self.layers

    def overlaps(self, other: Subrange) -> bool:
        return (self.mip < other.mip_end and other.mip < self.mip_end
                and self.layer < other.layer_end and other.layer < self.layer_end)

    def contains(self, other: Subrange) -> bool:
        return (self.mip <= other.mip and other.mip_end <= self.mip_end
                and self.layer <= other.layer and other.layer_end <= self.layer_end)

    def describe(self) -> str:
        def span(name: str, base: int, count: int) -> str:
            return f"{name} {base}" if count == 1 else f"{name}s {base}-{base + count - 1}"

        return f"{span('mip', self.mip, self.mips)}, {span('layer', self.layer, self.layers)}"


def parse_wiring(text: str) -> tuple[str, Selection]:
    """``name[.history]@range`` -> (``name[.history]``, its range); ValueError if malformed."""
    base, sep, rest = text.partition("@")
    if not sep:
        return text, Selection()
    mips: Span | None = None
    layers: Span | None = None
    for part in rest.split(","):
        m = _PART.match(part.strip())
        if m is None:
            raise ValueError(
                f"'{text}': '{part}' is not a subresource; write mip2, mips1-3, mips2-, "
                "layer0, layers0-5 or face3")
        what, first, dash, last = m.groups()
        start = int(first)
        if what in ("mip", "layer", "face"):
            if dash:
                raise ValueError(f"'{text}': '{what}' names one; write {what}s{first}-{last}")
            span: Span = (start, 1)
        elif dash and last:
            if int(last) < start:
                raise ValueError(f"'{text}': range {first}-{last} runs backwards")
            span = (start, int(last) - start + 1)
        elif dash:
            span = (start, None)
        else:
            span = (start, 1)
        if what.startswith("mip"):
            if mips is not None:
                raise ValueError(f"'{text}': mips given twice")
            mips = span
        else:
            if layers is not None:
                raise ValueError(f"'{text}': layers given twice")
            layers = span
    return base, Selection(mips, layers)


def resolve(selection: Selection, mips: int, layers: int) -> Subrange:
    """The concrete range of ``selection`` in an image of ``mips`` x ``layers``;
    ValueError naming what does not fit."""

    def one(span: Span | None, total: int, name: str) -> tuple[int, int]:
        if span is None:
            return (0, total)
        base, count = span
        count = total - base if count is None else count
        if base >= total or count < 1 or base + count > total:
            last = base + max(count, 1) - 1
            raise ValueError(f"{name} {base}" + (f"-{last}" if last != base else "")
                             + f" is outside the image's {total} {name}s")
        return (base, count)

    m = one(selection.mips, mips, "mip")
    a = one(selection.layers, layers, "layer")
    return Subrange(m[0], m[1], a[0], a[1])


def atoms(whole: Subrange, ranges: Iterable[Subrange]) -> list[Subrange]:
    """The coarsest split of ``whole`` into pieces that every range either holds or misses."""
    mip_cuts = {whole.mip, whole.mip_end}
    layer_cuts = {whole.layer, whole.layer_end}
    for r in ranges:
        mip_cuts |= {r.mip, r.mip_end}
        layer_cuts |= {r.layer, r.layer_end}
    ms = sorted(mip_cuts)
    ls = sorted(layer_cuts)
    return [
        Subrange(m0, m1 - m0, l0, l1 - l0)
        for m0, m1 in itertools.pairwise(ms)
        for l0, l1 in itertools.pairwise(ls)
    ]


def merge(ranges: Sequence[Subrange]) -> list[Subrange]:
    """Neighbouring ranges joined into rectangles: along mips first, then along layers."""
    out = sorted(set(ranges), key=lambda r: (r.layer, r.layers, r.mip))
    changed = True
    while changed:
        changed = False
        for key in (
            lambda r: (r.layer, r.layers, r.mip),  # same layers: join consecutive mips
            lambda r: (r.mip, r.mips, r.layer),  # same mips: join consecutive layers
        ):
            out.sort(key=key)
            joined: list[Subrange] = []
            for r in out:
                p = joined[-1] if joined else None
                if p is not None and p.layer == r.layer and p.layers == r.layers \
                        and p.mip_end == r.mip:
                    joined[-1] = Subrange(p.mip, p.mips + r.mips, p.layer, p.layers)
                    changed = True
                elif p is not None and p.mip == r.mip and p.mips == r.mips \
                        and p.layer_end == r.layer:
                    joined[-1] = Subrange(p.mip, p.mips, p.layer, p.layers + r.layers)
                    changed = True
                else:
                    joined.append(r)
            out = joined
    return sorted(out)
