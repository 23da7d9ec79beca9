"""``task=world_stats``: layout statistics of the procedural generator vs HouseExpo vs KTH, printed as
a table and logged (metrics ``<source>.<stat>``, the table as ``world_stats.md``, rows as JSON)."""

from __future__ import annotations

import logging

from hydra.utils import instantiate

from sensemap_bench.world.layout_stats import as_dict, plan_stats, summarise

log = logging.getLogger(__name__)

COLUMNS = [("plans", "plans", "{:.0f}"), ("rooms_median", "rooms/plan (median)", "{:.1f}"),
           ("rooms_mean", "rooms/plan (mean)", "{:.1f}"), ("median_room_m2_median", "room area m² (median)", "{:.1f}"),
           ("corridor_share_mean", "corridor share (mean)", "{:.3f}"), ("free_share_mean", "free share (mean)", "{:.3f}"),
           ("width_m_median", "width m (median)", "{:.1f}")]


def table(summaries: dict[str, dict[str, float]]) -> str:
    """Per-source floor-plan ``summaries`` as a Markdown table."""
    head = "| source | " + " | ".join(c[1] for c in COLUMNS) + " |"
    sep = "|---" * (len(COLUMNS) + 1) + "|"
    lines = [head, sep]
    for name, s in summaries.items():
        vals = [fmt.format(s[key]) if key in s else "–" for key, _, fmt in COLUMNS]
        lines.append(f"| {name} | " + " | ".join(vals) + " |")
    return "\n".join(lines)


def run(cfg, tracked_run):
    """Summarise the floor plans of each configured source (a source whose files are absent is skipped with a
    note)."""
    mpp = float(cfg.world.meters_per_pixel)
    summaries, rows = {}, []
    for name, node in cfg.task.sources.items():
        try:
            source = instantiate(node)
        except Exception as exc:
            if not isinstance(exc, FileNotFoundError) and not isinstance(exc.__cause__, FileNotFoundError) \
                    and "FileNotFoundError" not in str(exc):
                raise
            log.warning("world_stats: source %s unavailable (%s); skipped", name, exc)
            continue
        stats = [plan_stats(p, mpp) for p in source]
        rows += [as_dict(s) | {"set": name} for s in stats]
        summaries[name] = summarise(stats)
        tracked_run.log_metrics({f"{name}.{k}": v for k, v in summaries[name].items()})
    text = table(summaries)
    print(text)
    tracked_run.log_text(text + "\n", "world_stats.md")
    tracked_run.log_dict({"summaries": summaries, "plans": rows}, "world_stats.json")
    return summaries
