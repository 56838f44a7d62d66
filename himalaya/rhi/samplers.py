"""Sampler cache: named standard samplers and arbitrary ones by description."""

from __future__ import annotations

from typing import Any

from himalaya.rhi import vk
from himalaya.rhi.debug import DebugUtils
from himalaya.rhi.desc import SamplerDesc

_FILTER = {"linear": vk.VK_FILTER_LINEAR, "nearest": vk.VK_FILTER_NEAREST}
_MIP = {"linear": vk.VK_SAMPLER_MIPMAP_MODE_LINEAR, "nearest": vk.VK_SAMPLER_MIPMAP_MODE_NEAREST}
_WRAP = {
    "repeat": vk.VK_SAMPLER_ADDRESS_MODE_REPEAT,
    "clamp": vk.VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE,
    "mirror": vk.VK_SAMPLER_ADDRESS_MODE_MIRRORED_REPEAT,
    "border": vk.VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_BORDER,
}
_BORDER = {
    "transparent_black": vk.VK_BORDER_COLOR_FLOAT_TRANSPARENT_BLACK,
    "opaque_black": vk.VK_BORDER_COLOR_FLOAT_OPAQUE_BLACK,
    "opaque_white": vk.VK_BORDER_COLOR_FLOAT_OPAQUE_WHITE,
}


def _uniform(filt: str, wrap: str) -> SamplerDesc:
    return SamplerDesc(filt, filt, filt, wrap, wrap, wrap)  # type: ignore[arg-type]


STANDARD_SAMPLERS: dict[str, SamplerDesc] = {
    "linear_clamp": _uniform("linear", "clamp"),
    "linear_repeat": _uniform("linear", "repeat"),
    "nearest_clamp": _uniform("nearest", "clamp"),
    "nearest_repeat": _uniform("nearest", "repeat"),
    "linear_mirror": _uniform("linear", "mirror"),
}


class SamplerCache:
    def __init__(
        self, device: Any, debug: DebugUtils, *, anisotropy: bool, max_anisotropy: float
    ) -> None:
        self.device = device
        self.debug = debug
        self.anisotropy = anisotropy
        self.max_anisotropy = max_anisotropy
        self._by_desc: dict[SamplerDesc, Any] = {}

    def get(self, which: str | SamplerDesc) -> Any:
        """A ``VkSampler``: by standard name (``"linear_clamp"``...) or by description."""
        if isinstance(which, str):
            desc = STANDARD_SAMPLERS.get(which)
            if desc is None:
                known = ", ".join(STANDARD_SAMPLERS)
                raise KeyError(f"unknown sampler '{which}' (standard samplers: {known})")
        else:
            desc = which
        sampler = self._by_desc.get(desc)
        if sampler is None:
            sampler = self._create(desc, which if isinstance(which, str) else "sampler")
            self._by_desc[desc] = sampler
        return sampler

    def _create(self, d: SamplerDesc, name: str) -> Any:
        aniso = self.anisotropy and d.anisotropy > 1.0
        compare = d.compare_op is not None
        info = vk.VkSamplerCreateInfo(
            magFilter=_FILTER[d.mag_filter],
            minFilter=_FILTER[d.min_filter],
            mipmapMode=_MIP[d.mip_filter],
            addressModeU=_WRAP[d.wrap_u],
            addressModeV=_WRAP[d.wrap_v],
            addressModeW=_WRAP[d.wrap_w],
            mipLodBias=d.mip_bias,
            anisotropyEnable=vk.VK_TRUE if aniso else vk.VK_FALSE,
            maxAnisotropy=min(d.anisotropy, self.max_anisotropy) if aniso else 1.0,
            compareEnable=vk.VK_TRUE if compare else vk.VK_FALSE,
            compareOp=getattr(vk, f"VK_COMPARE_OP_{d.compare_op.upper()}") if compare else 0,
            minLod=d.min_lod,
            maxLod=d.max_lod,
            borderColor=_BORDER[d.border],
        )
        sampler = vk.vkCreateSampler(self.device, info, None)
        self.debug.set_name(sampler, vk.VK_OBJECT_TYPE_SAMPLER, name)
        return sampler

    def destroy(self) -> None:
        for sampler in self._by_desc.values():
            vk.vkDestroySampler(self.device, sampler, None)
        self._by_desc.clear()
