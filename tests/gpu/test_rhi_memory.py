"""The sub-allocator: block sharing, alignment, granularity, merging, release, stats."""

from __future__ import annotations

import itertools
import random

import pytest

from himalaya.rhi import vk
from himalaya.rhi.context import Context
from himalaya.rhi.desc import ImageDesc
from himalaya.rhi.memory import Allocator, Block

pytestmark = pytest.mark.gpu

MiB = 1024 * 1024


def _intervals_disjoint(spans: list[tuple[int, int]]) -> bool:
    spans = sorted(spans)
    return all(a_end <= b_start for (_, a_end), (b_start, _) in itertools.pairwise(spans))


def test_block_best_fit_alignment_and_merge() -> None:
    block = Block(None, 4096, 0, None)
    a = block.try_allocate(100, 1, "linear", 1)
    b = block.try_allocate(200, 256, "linear", 1)
    c = block.try_allocate(50, 64, "linear", 1)
    assert a == 0 and b == 256 and c is not None and c % 64 == 0
    assert _intervals_disjoint([(a, a + 100), (b, b + 200), (c, c + 50)])
    block.release(b)
    # best fit: a 150-byte request lands in the hole b left, not at the end
    d = block.try_allocate(150, 1, "linear", 1)
    assert d is not None and d < 512
    for off in (a, c, d):
        block.release(off)
    assert block.empty and block.free_offsets == [0] and block.free_sizes == {0: 4096}
    assert block.try_allocate(4096, 1, "linear", 1) == 0
    assert block.try_allocate(1, 1, "linear", 1) is None


def test_block_respects_buffer_image_granularity() -> None:
    granularity = 1024
    block = Block(None, 16384, 0, None)
    buf = block.try_allocate(100, 16, "linear", granularity)
    img = block.try_allocate(100, 16, "optimal", granularity)
    buf2 = block.try_allocate(100, 16, "linear", granularity)
    assert buf == 0
    # linear and optimal resources never share a granularity page
    assert img is not None and img // granularity != (buf + 99) // granularity
    assert buf2 is not None and buf2 // granularity != (img + 99) // granularity
    # same-kind neighbours pack tightly
    buf3 = block.try_allocate(100, 16, "linear", granularity)
    assert buf3 is not None and buf3 // granularity == buf2 // granularity


def test_block_random_churn_keeps_invariants() -> None:
    rng = random.Random(7)
    block = Block(None, 1 << 20, 0, None)
    live: dict[int, int] = {}
    for _ in range(2000):
        if live and rng.random() < 0.45:
            off = rng.choice(list(live))
            block.release(off)
            del live[off]
        else:
            size, align = rng.randint(1, 5000), 1 << rng.randint(0, 8)
            off = block.try_allocate(size, align, rng.choice(["linear", "optimal"]), 64)
            if off is not None:
                assert off % align == 0
                live[off] = size
        assert _intervals_disjoint([(o, o + s) for o, s in live.items()])
        assert block.used == sum(live.values())
    for off in list(live):
        block.release(off)
    assert block.free_sizes == {0: 1 << 20}


def test_small_buffers_share_blocks_and_stats_add_up(vk_ctx: Context) -> None:
    res = vk_ctx.resources
    before = vk_ctx.memory.stats()
    handles = [
        res.create_buffer(
            f"small{i}", 256 + 16 * i, vk.VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, "device"
        )
        for i in range(64)
    ]
    stats = vk_ctx.memory.stats()
    assert stats.allocation_count == before.allocation_count + 64
    assert stats.block_count <= before.block_count + 1  # 64 buffers, at most one new block
    assert stats.dedicated_count == before.dedicated_count
    assert stats.bytes_allocated >= before.bytes_allocated + sum(256 + 16 * i for i in range(64))
    assert stats.bytes_reserved >= stats.bytes_allocated

    buffers = [res.buffer(h) for h in handles]
    memories = {int(vk.ffi.cast("uintptr_t", b.allocation.memory)) for b in buffers}
    assert len(memories) <= 2
    req = vk.vkGetBufferMemoryRequirements(vk_ctx.device, buffers[0].vk)
    assert all(b.allocation.offset % req.alignment == 0 for b in buffers)
    per_memory: dict[int, list[tuple[int, int]]] = {}
    for b in buffers:
        key = int(vk.ffi.cast("uintptr_t", b.allocation.memory))
        per_memory.setdefault(key, []).append(
            (b.allocation.offset, b.allocation.offset + b.allocation.size)
        )
    assert all(_intervals_disjoint(spans) for spans in per_memory.values())
    assert all(b.address != 0 for b in buffers)

    for h in handles:
        res.destroy(h)
    after = vk_ctx.memory.stats()
    assert after.allocation_count == before.allocation_count
    assert after.bytes_allocated == before.bytes_allocated
    assert after.block_count <= before.block_count + 1


def test_blocks_are_released_and_large_images_dedicated(vk_ctx: Context) -> None:
    alloc = Allocator(
        vk_ctx.device,
        vk_ctx.physical_device,
        device_address=True,
        buffer_image_granularity=vk_ctx.caps.buffer_image_granularity,
        block_size=1 * MiB,
    )
    try:
        bits = (1 << len(alloc.type_flags)) - 1
        parts = [alloc.allocate(256 * 1024, 256, bits, "device") for _ in range(12)]
        stats = alloc.stats()
        assert stats.block_count == 3  # four 256 KiB allocations per 1 MiB block
        assert stats.bytes_allocated == 12 * 256 * 1024
        assert stats.bytes_reserved == 3 * MiB
        big = alloc.allocate(900 * 1024, 256, bits, "device")  # over half a block: dedicated
        assert big.dedicated and alloc.stats().dedicated_count == 1
        alloc.free(big)
        for a in parts:
            alloc.free(a)
        stats = alloc.stats()
        assert stats.allocation_count == 0 and stats.bytes_allocated == 0
        assert stats.block_count == 1  # one empty block is kept per memory type
        assert stats.dedicated_count == 0 and stats.bytes_reserved == 1 * MiB
    finally:
        alloc.destroy()

    res = vk_ctx.resources
    before = vk_ctx.memory.stats().dedicated_count
    usage = vk.VK_IMAGE_USAGE_SAMPLED_BIT | vk.VK_IMAGE_USAGE_TRANSFER_DST_BIT
    big_image = res.create_image("big", ImageDesc("rgba32f", 1024, 1040, usage=usage))  # > 16 MiB
    small_image = res.create_image("small", ImageDesc("rgba8", 16, 16, usage=usage))
    assert res.image(big_image).allocation.dedicated
    assert not res.image(small_image).allocation.dedicated
    assert vk_ctx.memory.stats().dedicated_count == before + 1
    res.destroy(big_image)
    res.destroy(small_image)
    assert vk_ctx.memory.stats().dedicated_count == before


def test_host_visible_buffers_are_mapped(vk_ctx: Context) -> None:
    res = vk_ctx.resources
    h = res.create_buffer("upload", 1024, vk.VK_BUFFER_USAGE_TRANSFER_SRC_BIT, "upload")
    buf = res.buffer(h)
    assert buf.mapped is not None and buf.mapped.shape == (1024,) and buf.mapped.flags.writeable
    buf.mapped[:] = 7
    assert int(buf.mapped.sum()) == 7 * 1024
    res.destroy(h)
