"""The executor: turns a compiled plan into device resources and recorded frames."""

from himalaya.graph.executor.executor import Executor

__all__ = ["Executor"]
