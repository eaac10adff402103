"""Figures beside their baselines, and targets said met or missed by how much.

Every benchmark prints its targets through `target`, one line each starting with "target:",
so that run_all.py can gather them into one summary.
"""

from __future__ import annotations

from pathlib import Path

TARGET_PREFIX = "target:"


def figure(what: str, value: str, baseline: str | None = None) -> None:
    """One measured figure, with the baseline it is to be read against."""
    print(f"  {what}: {value}" + (f"   (baseline: {baseline})" if baseline else ""))


def target(what: str, measured: float, limit: float, unit: str = "", at_least: bool = False) -> bool:
    """Prints whether `measured` is within `limit` (at most, or at least), and by how much it
    misses; returns whether it is met."""
    met = measured >= limit if at_least else measured <= limit
    bound = ">=" if at_least else "<="
    verdict = "met" if met else f"MISSED by {_miss(measured, limit, unit)}"
    print(f"{TARGET_PREFIX} {what}: {_number(measured)}{unit}, wanted {bound} {_number(limit)}{unit}: {verdict}")
    return met


def _miss(measured: float, limit: float, unit: str) -> str:
    gap = abs(measured - limit)
    relative = f" ({gap / abs(limit) * 100:.0f} % of the limit)" if limit else ""
    return f"{_number(gap)}{unit}{relative}"


def _number(value: float) -> str:
    if abs(value) >= 1000:
        return f"{value:,.0f}"
    return f"{value:.3g}" if abs(value) < 10 else f"{value:.1f}"


def peak_rss_mb() -> float:
    """This process's peak resident memory (VmHWM), in MB."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    import resource
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
