"""The memory budget of readers and of options that size work (``SPECBASIS_MAX_BYTES``).

A file says how much it holds before it is read (an ``.npy`` header's shape, a Matrix
Market size line, a zip member's inflated size), and a reader that believes it allocates
that much before looking further: a few bytes can ask for terabytes. Every reader checks
such a claim with :func:`check_memory` first, against a budget of ``SPECBASIS_MAX_BYTES``
bytes from the environment, by default a quarter of the machine's memory (a reader's
result is copied a few times by validation and the numerics after it).

Compressed data is also checked for its ratio: deflate inflates at most ~1032-fold, which
only near-constant data reaches. Above :data:`RATIO_FLOOR` inflated bytes, a member or
variable that inflates more than :data:`MAX_RATIO`-fold is refused as a likely
decompression bomb unless ``SPECBASIS_MAX_BYTES`` is set, which says the user expects
large data and takes the budget as the only limit.
"""

from __future__ import annotations

import os

from .errors import MemoryBudgetError, SpecbasisError

#: Name of the environment variable that sets the budget, in bytes.
ENV = "SPECBASIS_MAX_BYTES"
#: Fraction of the machine's memory taken as the budget when ``SPECBASIS_MAX_BYTES`` is unset.
DEFAULT_FRACTION = 0.25
#: Budget when the machine's memory cannot be found.
FALLBACK_BYTES = 4 << 30
#: Inflation ratio above which compressed data is taken for a bomb (see the module notes).
MAX_RATIO = 200
#: Inflated size below which the ratio is not checked (small arrays of zeros are common).
RATIO_FLOOR = 64 << 20

__all__ = ["ENV", "check_memory", "check_ratio", "human_bytes", "inflation_limit",
           "machine_memory", "memory_budget"]


def human_bytes(n: float) -> str:
    """``n`` bytes as ``'4.0 GiB'``."""
    n = float(n)
    for unit in ("bytes", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024 or unit == "PiB":
            return f"{n:.0f} {unit}" if unit == "bytes" else f"{n:.1f} {unit}"
        n /= 1024
    raise AssertionError  # pragma: no cover


def machine_memory() -> int | None:
    """Physical memory of the machine in bytes (None if it cannot be found)."""
    try:
        pages, size = os.sysconf("SC_PHYS_PAGES"), os.sysconf("SC_PAGE_SIZE")
        if pages > 0 and size > 0:
            return int(pages) * int(size)
    except (AttributeError, ValueError, OSError):
        pass
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemTotal:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def _explicit() -> int | None:
    """The budget set in the environment, or None; a SpecbasisError if it is not a size."""
    text = os.environ.get(ENV)
    if text is None or not text.strip():
        return None
    try:
        value = float(text.strip().replace("_", ""))
    except ValueError:
        value = float("nan")
    if not value >= 1 or value == float("inf"):
        raise SpecbasisError(
            f"{ENV}: {text!r} in the environment is not a memory budget; expected a whole "
            "number of bytes >= 1, e.g. 8000000000 (8 GB)"
        )
    return int(value)


def memory_budget() -> int:
    """Bytes a reader (or an option that sizes work) may allocate for one array."""
    explicit = _explicit()
    if explicit is not None:
        return explicit
    total = machine_memory()
    return FALLBACK_BYTES if total is None else int(total * DEFAULT_FRACTION)


def _origin(budget: int) -> str:
    if _explicit() is not None:
        return f"{ENV}={budget}"
    total = machine_memory()
    share = f"a quarter of this machine's {human_bytes(total)}" if total else "the default"
    return f"{share}; set {ENV} (bytes) to change it"


def check_memory(needed: int, what: str, remedy: str = "") -> None:
    """Raise :class:`MemoryBudgetError` if ``needed`` bytes exceed the budget.

    ``what`` starts the message and names the argument or file and the allocation
    (``"path: 'big.npz': array 'matrix' (2**20, 2**20) float64"``); ``remedy``, if
    given, ends it with what to do besides raising the budget.
    """
    budget = memory_budget()
    needed = int(needed)
    if needed <= budget:
        return
    tail = f"; {remedy}" if remedy else ""
    raise MemoryBudgetError(
        f"{what} would need about {human_bytes(needed)} ({needed:,} bytes) of memory, above "
        f"the budget of {human_bytes(budget)} ({_origin(budget)}){tail}",
        needed=needed, budget=budget,
    )


def check_ratio(inflated: int, compressed: int, what: str) -> None:
    """Refuse compressed data that inflates more than :data:`MAX_RATIO`-fold (a bomb).

    Not applied below :data:`RATIO_FLOOR` inflated bytes, nor when ``SPECBASIS_MAX_BYTES``
    is set (then the budget alone limits); :func:`check_memory` applies in every case.
    """
    if inflated <= RATIO_FLOOR or _explicit() is not None:
        return
    ratio = inflated / max(int(compressed), 1)
    if ratio > MAX_RATIO:
        raise MemoryBudgetError(
            f"{what} inflates {ratio:,.0f}-fold, from {human_bytes(compressed)} to "
            f"{human_bytes(inflated)}, more than the {MAX_RATIO}-fold of genuine data: it is "
            f"taken for a decompression bomb and not read; if the file is genuine (a large "
            f"array of nearly constant values), set {ENV} (bytes) to read it within that "
            "budget, or store it sparse or uncompressed",
            needed=inflated, budget=memory_budget(),
        )


def inflation_limit(compressed: int) -> int:
    """Inflated bytes of ``compressed`` bytes beyond which the data is refused in any case.

    A streaming reader counts the inflated size up to this and stops: beyond it either
    the budget or the ratio refuses, so inflating further would waste time.
    """
    budget = memory_budget()
    if _explicit() is not None:
        return budget
    return min(budget, max(RATIO_FLOOR, MAX_RATIO * int(compressed)))
