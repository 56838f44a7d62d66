"""GPU test fixtures: one validated Vulkan context per session, and a guard that fails
any test during which the validation layer reported a warning or an error."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest

_CTX_KEY = pytest.StashKey[Any]()


def _format(messages: list[str]) -> str:
    return "\n".join(f"  {m}" for m in messages)


@pytest.fixture(scope="session")
def vk_ctx() -> Iterator[Any]:
    try:
        from himalaya.rhi.context import Context
    except OSError as exc:  # no Vulkan loader on this machine
        pytest.skip(f"Vulkan unavailable: {exc}")
    ctx = Context.create(validation=True, sync_validation=True)
    yield ctx
    ctx.destroy()
    if ctx.validation.messages:
        # too late to fail a test: make it loud instead
        print(f"\nvalidation messages during context teardown:\n{_format(ctx.validation.messages)}")


@pytest.fixture(autouse=True)
def validation_guard(request: pytest.FixtureRequest) -> Iterator[None]:
    if request.node.get_closest_marker("gpu") is None:
        yield
        return
    ctx = request.getfixturevalue("vk_ctx")
    if ctx.validation.messages:
        # made while a module or session fixture set up, before this guard ran: clearing
        # them would hide a fixture's misuse of the API
        messages = list(ctx.validation.messages)
        ctx.validation.clear()
        pytest.fail(f"validation messages during fixture setup:\n{_format(messages)}",
                    pytrace=False)
    request.node.stash[_CTX_KEY] = ctx
    yield
    if ctx.validation.messages:
        messages = list(ctx.validation.messages)
        ctx.validation.clear()
        pytest.fail(
            f"validation messages during fixture teardown:\n{_format(messages)}", pytrace=False
        )


@pytest.hookimpl(wrapper=True)
def pytest_runtest_call(item: pytest.Item) -> Iterator[None]:
    result = yield
    ctx = item.stash.get(_CTX_KEY, None)
    if ctx is not None and ctx.validation.messages:
        messages = list(ctx.validation.messages)
        ctx.validation.clear()
        pytest.fail(
            f"{len(messages)} validation message(s) during the test:\n{_format(messages)}",
            pytrace=False,
        )
    return result
