"""Statistics across training seeds, as rliable recommends for few runs: per agent and metric,
the mean, a 95% percentile-bootstrap interval of the mean over seeds, and the interquartile
mean (IQM); plus the table and the figure (one point per seed) of a sweep folder.

The bootstrap draws from a fixed generator, so one set of per-seed figures always gives the
same interval.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

__all__ = [
    "METRICS",
    "Across",
    "across_seeds",
    "bootstrap_interval",
    "figure_svg",
    "interquartile_mean",
    "per_seed_rows",
    "table",
]

METRICS = ("success_rate", "median_path_error", "collision_free_rate")
"""The summary.json fields a sweep compares across seeds."""

BOOTSTRAP_DRAWS = 10_000
"""Resamples of the seeds per interval."""


@dataclass(frozen=True)
class Across:
    """One agent's metric across seeds: the per-seed values (sorted by seed), their mean, the
    95% bootstrap interval of the mean and the IQM."""

    values: list[float]
    mean: float
    ci95: tuple[float, float]
    iqm: float

    def to_dict(self) -> dict[str, Any]:
        """As plain JSON-ready data."""
        return asdict(self)


def interquartile_mean(values: Sequence[float]) -> float:
    """The mean of the middle half: ``floor(n/4)`` values cut from each end (as
    ``scipy.stats.trim_mean(values, 0.25)``, which rliable uses)."""
    x = np.sort(np.asarray(values, dtype=np.float64))
    cut = len(x) // 4
    return float(x[cut : len(x) - cut].mean())


def bootstrap_interval(values: Sequence[float], draws: int = BOOTSTRAP_DRAWS) -> tuple[float, float]:
    """The 95% percentile-bootstrap interval of the mean of ``values`` (seeds resampled with
    replacement); a single value is its own interval."""
    x = np.asarray(values, dtype=np.float64)
    if len(x) == 1:
        return float(x[0]), float(x[0])
    rng = np.random.default_rng(0)
    means = x[rng.integers(len(x), size=(draws, len(x)))].mean(axis=1)
    lo, hi = np.quantile(means, [0.025, 0.975])
    return float(lo), float(hi)


def across_seeds(summaries: Mapping[int, Mapping[str, Any]]) -> dict[str, dict[str, Across]]:
    """``{agent: {metric: Across}}`` from ``{seed: summary.json}``; an agent or metric missing
    from some seed's summary (a metric that was NaN, say) is taken over the seeds that have it."""
    out: dict[str, dict[str, Across]] = {}
    agents: list[str] = []
    for summary in summaries.values():
        agents += [a for a in summary.get("agent_order", summary["agents"]) if a not in agents]
    for agent in agents:
        per_metric: dict[str, Across] = {}
        for metric in METRICS:
            values = [
                float(v)
                for _, s in sorted(summaries.items())
                if (v := s["agents"].get(agent, {}).get(metric)) is not None and math.isfinite(v)
            ]
            if values:
                per_metric[metric] = Across(
                    values=values,
                    mean=float(np.mean(values)),
                    ci95=bootstrap_interval(values),
                    iqm=interquartile_mean(values),
                )
        out[agent] = per_metric
    return out


def table(stats: Mapping[str, Mapping[str, Across]], summaries: Mapping[int, Mapping[str, Any]]) -> str:
    """The Markdown table of BENCHMARKS.md: one row per agent, ``mean [95% interval] (IQM)``
    per metric in percent, and the first seed's own figures (the single-seed run a reader
    would otherwise quote)."""
    first = min(summaries)
    seeds = " ".join(str(s) for s in sorted(summaries))
    head = "| agent | " + " | ".join(f"{m} % mean [95%] (IQM)" for m in METRICS)
    head += f" | seed {first} alone: " + " / ".join(METRICS) + " % |"
    rule = "| --- " * (len(METRICS) + 2) + "|"
    intro = f"Across {len(summaries)} training seeds ({seeds}): mean [95% bootstrap interval] (IQM), in %."
    rows = [intro, "", head, rule]

    def percent(v: Any) -> str:
        return f"{100 * v:.1f}" if isinstance(v, (int, float)) and math.isfinite(v) else "-"

    for agent, metrics in stats.items():
        cells = [
            f"{percent(m.mean)} [{percent(m.ci95[0])}, {percent(m.ci95[1])}] ({percent(m.iqm)})"
            if (m := metrics.get(name))
            else "-"
            for name in METRICS
        ]
        own = summaries[first]["agents"].get(agent, {})
        cells.append(" / ".join(percent(own.get(name)) for name in METRICS))
        rows.append(f"| {agent} | " + " | ".join(cells) + " |")
    return "\n".join(rows) + "\n"


def figure_svg(stats: Mapping[str, Mapping[str, Across]]) -> str:
    """One panel per metric: a point per seed for each agent, with the mean (bar) and the 95%
    interval (line), every metric on 0..1 (median path error clipped at 1)."""
    agents = list(stats)
    width, panel, top, left, bottom = 320, 200, 30, 40, 90
    svg = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width * len(METRICS)}" '
        f'height="{top + panel + bottom}" font-family="DejaVu Sans, sans-serif" font-size="11">',
        '<rect width="100%" height="100%" fill="white"/>',
    ]
    step = (width - left - 10) / max(len(agents), 1)

    def y(v: float) -> float:
        return top + panel * (1.0 - min(max(v, 0.0), 1.0))

    for p, metric in enumerate(METRICS):
        x0 = p * width + left
        svg.append(f'<text x="{x0}" y="{top - 12}" font-weight="bold">{metric}</text>')
        svg.append(f'<line x1="{x0}" y1="{top}" x2="{x0}" y2="{top + panel}" stroke="black"/>')
        for tick in (0.0, 0.5, 1.0):
            svg.append(f'<text x="{x0 - 6}" y="{y(tick) + 4}" text-anchor="end">{tick:g}</text>')
            svg.append(f'<line x1="{x0}" y1="{y(tick)}" x2="{x0 + width - left - 10}" y2="{y(tick)}" stroke="#ddd"/>')
        for i, agent in enumerate(agents):
            cx = x0 + step * (i + 0.5)
            m = stats[agent].get(metric)
            if m is not None:
                svg.append(f'<line x1="{cx}" y1="{y(m.ci95[0])}" x2="{cx}" y2="{y(m.ci95[1])}" stroke="#888" stroke-width="3"/>')
                svg.append(f'<line x1="{cx - 8}" y1="{y(m.mean)}" x2="{cx + 8}" y2="{y(m.mean)}" stroke="black" stroke-width="2"/>')
                for k, v in enumerate(m.values):
                    jitter = (k - (len(m.values) - 1) / 2) * 2.5
                    svg.append(f'<circle cx="{cx + jitter:.1f}" cy="{y(v):.1f}" r="3" fill="#1f77b4" fill-opacity="0.7"/>')
            ty = top + panel + 8
            svg.append(f'<text transform="translate({cx + 4},{ty}) rotate(60)">{agent}</text>')
    svg.append("</svg>")
    return "\n".join(svg) + "\n"


def per_seed_rows(summaries: Mapping[int, Mapping[str, Any]]) -> Iterable[list[Any]]:
    """``[seed, agent, *METRICS]`` rows of the per-seed table, by seed then agent order."""
    for seed, summary in sorted(summaries.items()):
        for agent in summary.get("agent_order", summary["agents"]):
            values = summary["agents"][agent]
            yield [seed, agent, *(values.get(m) for m in METRICS)]
