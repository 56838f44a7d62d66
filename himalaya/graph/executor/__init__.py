"""The executor: turns a compiled plan into device resources and recorded frames, and runs
jobs (pipelines for N iterations, with sinks)."""

from himalaya.graph.executor.executor import Executor
from himalaya.graph.executor.jobs import Job, JobRun, Sink

__all__ = ["Executor", "Job", "JobRun", "Sink"]
