"""Pass plugins shipped with Himalaya; importing this package registers them."""

from himalaya.passes import examples, tonemap

__all__ = ["examples", "tonemap"]
