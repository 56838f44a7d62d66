"""Errors the CLI reports as one message and exit status 2, without a traceback."""

from __future__ import annotations


class UsageError(Exception):
    pass
