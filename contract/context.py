"""What a stage may ask of the runner while it works: how many threads it may use, and a progress
reporter for long loops. Stages take ``ctx: StageContext | None``; ``None`` (a stage called from a test
or a notebook) means one thread and no progress display."""

from __future__ import annotations

from typing import Iterable, Protocol, TypeVar, runtime_checkable

T = TypeVar("T")


@runtime_checkable
class StageContext(Protocol):
    #: threads a stage may run at once (``lfd run --jobs``)
    jobs: int

    def track(self, iterable: Iterable[T], description: str = "", total: int | None = None) -> Iterable[T]:
        """``iterable`` unchanged, its progress shown to the user where there is a terminal."""
        ...


def jobs(ctx: StageContext | None) -> int:
    """The threads a stage may use: ``ctx.jobs``, 1 without a context."""
    return max(1, int(getattr(ctx, "jobs", 1) or 1)) if ctx is not None else 1


def track(ctx: StageContext | None, iterable: Iterable[T], description: str = "",
          total: int | None = None) -> Iterable[T]:
    """``ctx.track(...)``, or ``iterable`` itself without a context."""
    return iterable if ctx is None else ctx.track(iterable, description, total)
