"""A window surface's swapchain: creation, recreation, acquire and present.

The images are imported into the resource pool so that the graph can render into them
like into any image. Synchronisation, per Vulkan's swapchain rules:
- one "acquired" semaphore per frame slot; the caller waits for the slot's previous frame
  before acquiring, so no wait on that semaphore is still pending when it is reused;
- one "rendered" semaphore per swapchain image, because a present's wait can only be known
  to have finished once the same image is acquired again.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

from himalaya.rhi import vk
from himalaya.rhi.context import Context
from himalaya.rhi.desc import ImageDesc
from himalaya.rhi.handles import ImageHandle

log = logging.getLogger("himalaya.vulkan")

SUBOPTIMAL = 1000001003
OUT_OF_DATE = -1000001004
UINT64_MAX = 0xFFFFFFFFFFFFFFFF
# formats the graph can write display-encoded values into, best first
FORMATS = {vk.VK_FORMAT_B8G8R8A8_UNORM: "bgra8", vk.VK_FORMAT_R8G8B8A8_UNORM: "rgba8"}
SRGB_NONLINEAR = 0
MAILBOX, IMMEDIATE, FIFO = 1, 0, 2


class SurfaceError(RuntimeError):
    pass


@dataclass(frozen=True)
class PresentTarget:
    """One frame's swapchain image (imported into the resource pool) and the binary
    semaphores around it: ``acquired`` is signalled by vkAcquireNextImageKHR, ``rendered``
    is what vkQueuePresentKHR waits for. ``capture``: copy the finished image to the host
    (a screenshot of exactly what is presented, overlay included)."""

    image: ImageHandle
    acquired: Any
    rendered: Any
    capture: bool = False


@dataclass(frozen=True)
class Acquired:
    index: int
    target: PresentTarget


class Swapchain:
    def __init__(self, ctx: Context, surface: Any, size: tuple[int, int], *,
                 vsync: bool = True) -> None:
        self.ctx = ctx
        self.surface = surface
        self.vsync = vsync
        self.handle: Any = None
        self.images: list[ImageHandle] = []
        self.extent = (0, 0)
        self.format = ""
        self.present_mode = FIFO
        self.generation = 0  # bumps on every recreation: cached per-image state is stale
        self.needs_recreate = False
        dev, inst = ctx.device, ctx.instance
        self._caps_fn = vk.instance_proc(inst, "vkGetPhysicalDeviceSurfaceCapabilitiesKHR")
        self._formats_fn = vk.instance_proc(inst, "vkGetPhysicalDeviceSurfaceFormatsKHR")
        self._modes_fn = vk.instance_proc(inst, "vkGetPhysicalDeviceSurfacePresentModesKHR")
        support_fn = vk.instance_proc(inst, "vkGetPhysicalDeviceSurfaceSupportKHR")
        self._create_fn = vk.device_proc(dev, "vkCreateSwapchainKHR")
        self._destroy_fn = vk.device_proc(dev, "vkDestroySwapchainKHR")
        self._images_fn = vk.device_proc(dev, "vkGetSwapchainImagesKHR")
        self._acquire_fn = vk.device_proc(dev, "vkAcquireNextImageKHR")
        self._present_fn = vk.device_proc(dev, "vkQueuePresentKHR")
        graphics = ctx.queues["graphics"]
        supported = vk.ffi.new("VkBool32*")
        vk.check(support_fn(ctx.physical_device, graphics.family, surface, supported),
                 "vkGetPhysicalDeviceSurfaceSupportKHR")
        if not supported[0]:
            raise SurfaceError(f"{ctx.caps.device_name} cannot present to this window from "
                               "its graphics queue")
        self._acquired = [self._semaphore(f"swapchain.acquired[{i}]")
                          for i in range(ctx.frames_in_flight)]
        self._rendered: list[Any] = []
        self._index = vk.ffi.new("uint32_t*")
        self._present_info = vk.ffi.new("VkPresentInfoKHR*")
        self._present_swapchain = vk.ffi.new("VkSwapchainKHR[1]")
        self._present_index = vk.ffi.new("uint32_t[1]")
        self._present_wait = vk.ffi.new("VkSemaphore[1]")
        self.recreate(size)

    # -- lifetime ---------------------------------------------------------------------------

    def recreate(self, size: tuple[int, int], vsync: bool | None = None) -> bool:
        """(Re)build for a framebuffer of ``size``; False while the window is minimised
        (zero area), in which case there is nothing to render into."""
        if vsync is not None:
            self.vsync = vsync
        ctx = self.ctx
        ctx.wait_idle()
        caps = vk.ffi.new("VkSurfaceCapabilitiesKHR*")
        vk.check(self._caps_fn(ctx.physical_device, self.surface, caps),
                 "vkGetPhysicalDeviceSurfaceCapabilitiesKHR")
        if caps.currentExtent.width != 0xFFFFFFFF:
            width, height = caps.currentExtent.width, caps.currentExtent.height
        else:
            width = min(max(size[0], caps.minImageExtent.width), caps.maxImageExtent.width)
            height = min(max(size[1], caps.minImageExtent.height), caps.maxImageExtent.height)
        old = self.handle
        self._release_images()
        if width == 0 or height == 0 or size[0] == 0 or size[1] == 0:
            if old is not None:
                self._destroy_fn(ctx.device, old, vk.ffi.NULL)
                self.handle = None
            self.extent = (0, 0)
            return False
        fmt, fmt_name = self._choose_format()
        self.present_mode = self._choose_mode()
        usage = vk.VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | vk.VK_IMAGE_USAGE_TRANSFER_SRC_BIT
        if caps.supportedUsageFlags & usage != usage:
            raise SurfaceError("the surface's images cannot be rendered into and copied")
        count = caps.minImageCount + 1
        if caps.maxImageCount:
            count = min(count, caps.maxImageCount)
        info = vk.ffi.new("VkSwapchainCreateInfoKHR*")
        info.sType = vk.VK_STRUCTURE_TYPE_SWAPCHAIN_CREATE_INFO_KHR
        info.surface = self.surface
        info.minImageCount = count
        info.imageFormat = fmt
        info.imageColorSpace = SRGB_NONLINEAR
        info.imageExtent.width, info.imageExtent.height = width, height
        info.imageArrayLayers = 1
        info.imageUsage = usage
        info.imageSharingMode = vk.VK_SHARING_MODE_EXCLUSIVE
        info.preTransform = caps.currentTransform
        info.compositeAlpha = _composite_alpha(caps.supportedCompositeAlpha)
        info.presentMode = self.present_mode
        info.clipped = 1
        info.oldSwapchain = old if old is not None else vk.ffi.NULL
        out = vk.ffi.new("VkSwapchainKHR*")
        vk.check(self._create_fn(ctx.device, info, vk.ffi.NULL, out), "vkCreateSwapchainKHR")
        if old is not None:
            self._destroy_fn(ctx.device, old, vk.ffi.NULL)
        self.handle = out[0]
        self.extent = (width, height)
        self.format = fmt_name
        n = vk.ffi.new("uint32_t*")
        vk.check(self._images_fn(ctx.device, self.handle, n, vk.ffi.NULL),
                 "vkGetSwapchainImagesKHR")
        raw = vk.ffi.new("VkImage[]", n[0])
        vk.check(self._images_fn(ctx.device, self.handle, n, raw), "vkGetSwapchainImagesKHR")
        desc = ImageDesc(fmt_name, width, height, usage=usage)
        self.images = [ctx.resources.import_image(f"swapchain[{i}]", raw[i], desc)
                       for i in range(n[0])]
        self._rendered = [self._semaphore(f"swapchain.rendered[{i}]") for i in range(n[0])]
        self.generation += 1
        self.needs_recreate = False
        log.info("swapchain %dx%d %s, %d images, %s", width, height, fmt_name, n[0],
                 {FIFO: "FIFO (vsync)", MAILBOX: "MAILBOX", IMMEDIATE: "IMMEDIATE"}.get(
                     self.present_mode, str(self.present_mode)))
        return True

    def destroy(self) -> None:
        self.ctx.wait_idle()
        self._release_images()
        if self.handle is not None:
            self._destroy_fn(self.ctx.device, self.handle, vk.ffi.NULL)
            self.handle = None
        for s in self._acquired:
            vk.lib.vkDestroySemaphore(self.ctx.device, s, vk.ffi.NULL)
        self._acquired = []

    # -- per frame --------------------------------------------------------------------------

    def acquire(self, slot: int, *, capture: bool = False) -> Acquired | None:
        """The next image for frame slot ``slot`` (whose previous frame has finished), or
        None when the swapchain is out of date (recreate, then try again)."""
        if self.handle is None:
            return None
        sem = self._acquired[slot]
        result = self._acquire_fn(self.ctx.device, self.handle, UINT64_MAX, sem,
                                  vk.ffi.NULL, self._index)
        if result == OUT_OF_DATE:
            self.needs_recreate = True
            return None
        if result == SUBOPTIMAL:
            self.needs_recreate = True  # still presentable: this frame goes ahead
        elif result != 0:
            vk.check(result, "vkAcquireNextImageKHR")
        i = int(self._index[0])
        return Acquired(i, PresentTarget(self.images[i], sem, self._rendered[i], capture))

    def present(self, acquired: Acquired) -> None:
        """Queue the image for display; marks the swapchain for recreation when the
        surface changed."""
        info = self._present_info
        info.sType = vk.VK_STRUCTURE_TYPE_PRESENT_INFO_KHR
        self._present_wait[0] = acquired.target.rendered
        info.waitSemaphoreCount = 1
        info.pWaitSemaphores = self._present_wait
        self._present_swapchain[0] = self.handle
        self._present_index[0] = acquired.index
        info.swapchainCount = 1
        info.pSwapchains = self._present_swapchain
        info.pImageIndices = self._present_index
        result = self._present_fn(self.ctx.queues["graphics"].handle, info)
        if result in (OUT_OF_DATE, SUBOPTIMAL):
            self.needs_recreate = True
        elif result != 0:
            vk.check(result, "vkQueuePresentKHR")

    # -- internals --------------------------------------------------------------------------

    def _semaphore(self, name: str) -> Any:
        info = vk.ffi.new("VkSemaphoreCreateInfo*")
        info.sType = vk.VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO
        out = vk.ffi.new("VkSemaphore*")
        vk.check(vk.lib.vkCreateSemaphore(self.ctx.device, info, vk.ffi.NULL, out),
                 "vkCreateSemaphore")
        self.ctx.debug.set_name(out[0], vk.VK_OBJECT_TYPE_SEMAPHORE, name)
        return out[0]

    def _release_images(self) -> None:
        for h in self.images:
            self.ctx.resources.destroy(h)
        self.images = []
        for s in self._rendered:
            vk.lib.vkDestroySemaphore(self.ctx.device, s, vk.ffi.NULL)
        self._rendered = []

    def _surface_list(self, fn: Any, item: str, what: str) -> Any:
        """A surface query of Vulkan's count-then-fill kind."""
        n = vk.ffi.new("uint32_t*")
        pd = self.ctx.physical_device
        vk.check(fn(pd, self.surface, n, vk.ffi.NULL), what)
        items = vk.ffi.new(f"{item}[]", n[0])
        vk.check(fn(pd, self.surface, n, items), what)
        return items

    def _choose_format(self) -> tuple[int, str]:
        formats = self._surface_list(self._formats_fn, "VkSurfaceFormatKHR",
                                     "vkGetPhysicalDeviceSurfaceFormatsKHR")
        offered = {(f.format, f.colorSpace) for f in formats}
        for fmt, name in FORMATS.items():
            if (fmt, SRGB_NONLINEAR) in offered:
                return fmt, name
        raise SurfaceError("the surface offers no 8-bit UNORM BGRA/RGBA format")

    def _choose_mode(self) -> int:
        if self.vsync:
            return FIFO  # always supported
        offered = set(self._surface_list(self._modes_fn, "VkPresentModeKHR",
                                         "vkGetPhysicalDeviceSurfacePresentModesKHR"))
        for mode in (MAILBOX, IMMEDIATE):
            if mode in offered:
                return mode
        return FIFO


def _composite_alpha(supported: int) -> int:
    for bit in (vk.VK_COMPOSITE_ALPHA_OPAQUE_BIT_KHR, vk.VK_COMPOSITE_ALPHA_INHERIT_BIT_KHR):
        if supported & bit:
            return bit
    return supported & -supported
