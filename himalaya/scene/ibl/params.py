"""The knobs of an IBL bake, validated once, and the image sizes they imply."""

from __future__ import annotations

from dataclasses import asdict, dataclass

# The irradiance integral reads the environment mip with at most this face size: the
# cosine lobe is so wide that finer texels change nothing but the cost.
IRRADIANCE_SOURCE_SIZE = 32


def _power_of_two(value: int) -> bool:
    return value > 0 and value & (value - 1) == 0


@dataclass(frozen=True)
class BakeParams:
    """``cube_size``: face size of the environment (and of prefiltered mip 0), a power
    of two; ``irradiance_size``: face size of the irradiance cube; ``specular_mips``:
    prefiltered mips, mip m holding perceptual roughness m / (specular_mips - 1);
    ``samples``: GGX samples per prefiltered texel; ``lut_size`` / ``lut_samples``: the
    BRDF LUT's resolution and samples per texel."""

    cube_size: int = 256
    irradiance_size: int = 32
    specular_mips: int = 6
    samples: int = 256
    lut_size: int = 128
    lut_samples: int = 1024

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ValueError(f"IBL bake: {name} must be a positive integer, got {value!r}")
        if not _power_of_two(self.cube_size):
            raise ValueError(f"IBL bake: cube_size must be a power of two, got {self.cube_size}")
        if not 2 <= self.specular_mips <= self.environment_mips:
            raise ValueError(
                f"IBL bake: specular_mips must be in [2, {self.environment_mips}] for a "
                f"{self.cube_size}^2 cube, got {self.specular_mips}"
            )

    @property
    def environment_mips(self) -> int:
        """The full chain down to 1x1."""
        return self.cube_size.bit_length()

    @property
    def irradiance_source_mip(self) -> int:
        size = min(self.cube_size, IRRADIANCE_SOURCE_SIZE)
        return (self.cube_size // size).bit_length() - 1

    def roughness(self, mip: int) -> float:
        """Perceptual roughness stored in prefiltered mip ``mip``."""
        return mip / (self.specular_mips - 1)

    def as_dict(self) -> dict[str, int]:
        return asdict(self)
