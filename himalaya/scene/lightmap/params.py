"""The knobs of lightmap UV generation and atlas layout, with their units."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class LightmapUVParams(BaseModel):
    """How densely and how far apart lightmap texels are laid out."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    texel_density: float = Field(
        16.0, gt=0.0, le=4096.0, description="lightmap texels per metre of world-space "
        "surface (on the largest instance of a mesh)", json_schema_extra={"unit": "texels/m"})
    padding: int = Field(
        2, ge=1, le=16, description="empty texels between charts, and around each "
        "instance's rectangle, so bilinear filtering never reads a neighbour",
        json_schema_extra={"unit": "texels"})
    page_size: int = Field(
        1024, ge=64, le=8192, multiple_of=4, description="width and height of one atlas "
        "page; instances that do not fit open another page", json_schema_extra={"unit": "texels"})
