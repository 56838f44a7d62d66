"""Do the raster path and the path tracer see the same scene? First-hit ids, depth,
normal and albedo of both, compared per pixel (``himalaya parity``)."""

from himalaya.app.parity.compare import FirstHit, MaterialFlags, ParityReport, compare_first_hits
from himalaya.app.parity.render import render_first_hits

__all__ = ["FirstHit", "MaterialFlags", "ParityReport", "compare_first_hits",
           "render_first_hits"]
