"""Errors a user can act on: each names the file, the line and the field."""

from __future__ import annotations


class GraphError(Exception):
    """A problem in a pipeline file or in the graph it describes."""

    def __init__(
        self,
        message: str,
        *,
        file: str | None = None,
        line: int | None = None,
        field: str | None = None,
    ) -> None:
        self.message = message
        self.file = file
        self.line = line
        self.field = field
        super().__init__(str(self))

    def __str__(self) -> str:
        where = self.file or "<pipeline>"
        if self.line is not None:
            where += f":{self.line}"
        field = f" {self.field}:" if self.field else ""
        return f"{where}:{field} {self.message}"


class GraphErrors(GraphError):
    """Several errors found in one pass over a file; reported together."""

    def __init__(self, errors: list[GraphError]) -> None:
        self.errors = errors
        first = errors[0]
        super().__init__(first.message, file=first.file, line=first.line, field=first.field)

    def __str__(self) -> str:
        return "\n".join(GraphError.__str__(e) for e in self.errors)
