"""The one way the benchmarks print their results: a left-aligned table of (measure, value[, note]) rows."""

from __future__ import annotations

from collections.abc import Sequence


def print_table(title: str, rows: Sequence[tuple[str, ...]]) -> None:
    """Print ``rows`` under a header line ``title | value | note``."""
    width = max(len(title), *(len(row[0]) for row in rows))
    print(f"{title:<{width}}  {'value':>16}  note")
    print("-" * (width + 40))
    for name, value, *note in rows:
        print(f"{name:<{width}}  {value:>16}  {' '.join(note)}".rstrip())
