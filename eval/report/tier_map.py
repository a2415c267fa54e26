"""The tier map's outputs: its tables (CSV, Markdown), the heat map, a sentence per tier, and an HTML page
beside each tier's own leaderboard (one subdirectory per tier, as ``gmmcd leaderboard`` writes it)."""

from __future__ import annotations

import html
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from eval.bench.leaderboard import LeaderboardResult
from eval.bench.tier_map import TierMap, tier_map
from eval.output_dir import output_dir
from eval.report.html_report import image_tag
from eval.report.outputs import write_outputs
from eval.report.tables import columns_shown, readable, with_ci

KENDALL_COLUMNS = {"tier_a": "tier A", "tier_b": "tier B", "tau": "Kendall tau", "p_value": "p"}


def cell(mean: float, low: float, high: float, points: bool = False, decimals: int = 1) -> str:
    """A figure (a rate, shown in %) with its CI: "54.0 [43.2, 61.4]"; differences signed (``points``)."""
    fmt = f"{{:{'+' if points else ''}.{decimals}f}}"
    if not np.isfinite(low):
        return fmt.format(100 * mean)
    return f"{fmt.format(100 * mean)} [{fmt.format(100 * low)}, {fmt.format(100 * high)}]"


def headline_table(tiers: TierMap) -> pd.DataFrame:
    """Detectors (rows, best on the first tier first) by tiers: FP@TP90 % [95 % CI]."""
    h = tiers.headline
    first = h[h.tier == h.tier.iloc[0]].sort_values("fp_at_tp90").detector
    table = pd.DataFrame(index=list(first))
    for tier, g in h.groupby("tier", sort=False):
        g = g.set_index("detector")
        table[tier] = [cell(*g.loc[d, ["fp_at_tp90", "ci_low", "ci_high"]]) if d in g.index else "n/a" for d in first]
    return table.rename_axis("detector").reset_index()


def sentences(tiers: TierMap) -> list[str]:
    """One sentence per tier: who wins there, whether that is resolved, and the paired GMM - TR difference."""
    pair = tiers.pair.set_index("tier") if len(tiers.pair) else pd.DataFrame()
    out = []
    for row in tiers.winners.itertuples():
        small = abs(100 * row.mean_diff) < 1  # a lead of tenths of a point: one decimal would show "0.1 [0.1, 0.1]"
        lead = (f"ahead of {row.runner_up} by {cell(-row.mean_diff, -row.ci_high, -row.ci_low, decimals=2 if small else 1)}"
                " points"
                + (" (resolved)" if row.resolved else " (not distinguishable)"))
        text = f"**{row.tier}**: {row.best} wins at {100 * row.fp_at_tp90:.1f} % FP at 90 % TP, {lead}"
        if row.tier in pair.index:
            p = pair.loc[row.tier]
            verdict = ("not distinguishable" if not p.resolved else
                       "the GMM is better" if p.mean_diff < 0 else "the GMM is worse")
            text += f"; GMM - TR {cell(p.mean_diff, p.ci_low, p.ci_high, points=True)} points: {verdict}"
        out.append(text + ".")
    return out


def tier_map_markdown(tiers: TierMap) -> str:
    kendall = tiers.kendall.assign(tau=tiers.kendall.tau.round(2), p_value=tiers.kendall.p_value.map("{:.2g}".format))
    if len(tiers.pair):
        pair = tiers.pair.assign(**{"GMM - TR (points)": [cell(r.mean_diff, r.ci_low, r.ci_high, points=True)
                                                          for r in tiers.pair.itertuples()],
                                    "CI half-width": (100 * tiers.pair.half_width).round(1)})
        pairs = ["The paired GMM - TR difference per tier (points, a negative one favours the GMM):",
                 pair[["tier", "GMM - TR (points)", "CI half-width", "resolved"]].to_markdown(index=False)]
    else:
        pairs = ["(No GMM - TR difference: the run lacks one of the two.)"]
    shares = ", ".join(f"{tier} {100 * share:.0f} %" for tier, share in tiers.observable_share.items()
                       if np.isfinite(share))
    return "\n\n".join([
        "FP at 90 % TP (%) [95 % bootstrap CI over arms], per tier:",
        headline_table(tiers).to_markdown(index=False),
        *([f"Observable share of the collision time: {shares} (a noisier tier has less: compare detectors within a "
           "tier, not tiers with each other)."] if shares else []),
        *pairs,
        "Kendall tau of the detectors' ranking between tiers:",
        kendall.rename(columns=KENDALL_COLUMNS).to_markdown(index=False),
        "\n".join(f"- {s}" for s in sentences(tiers)),
    ]) + "\n"


def heat_map(tiers: TierMap, path: Path) -> Path:
    """Detectors by tiers, coloured by FP at 90 % TP, each cell with its value and CI."""
    table = tiers.headline.pivot(index="detector", columns="tier", values="fp_at_tp90")
    order = tiers.headline[tiers.headline.tier == tiers.headline.tier.iloc[0]].sort_values("fp_at_tp90").detector
    table = table.loc[list(order), list(dict.fromkeys(tiers.headline.tier))]
    fig = Figure(figsize=(1.9 * table.shape[1] + 2.2, 0.55 * table.shape[0] + 1.4))
    ax = fig.subplots()
    image = ax.imshow(100 * table.to_numpy(), cmap="viridis_r", aspect="auto")
    by = tiers.headline.set_index(["tier", "detector"])
    for i, detector in enumerate(table.index):
        for j, tier in enumerate(table.columns):
            r = by.loc[(tier, detector)]
            ax.text(j, i, cell(r.fp_at_tp90, r.ci_low, r.ci_high).replace(" [", "\n["), ha="center", va="center",
                    fontsize=7, color="white" if r.fp_at_tp90 > np.nanmean(table.to_numpy()) else "black")
    share = tiers.observable_share
    ax.set_xticks(range(table.shape[1]), [f"tier {t}" + (f"\n{100 * share[t]:.0f} % observable" if np.isfinite(
        share.get(t, np.nan)) else "") for t in table.columns])
    ax.set_yticks(range(table.shape[0]), table.index)
    fig.colorbar(image, ax=ax, label="FP at 90 % TP (%)")
    ax.set_title("FP at 90 % TP per detector and hardware tier [95 % CI over arms]", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return Path(path)


def write_tier_map(results: dict[str, LeaderboardResult], out: str | Path, force: bool = False,
                   jobs: int = 1, figures: Path | None = None) -> dict[str, Path]:
    """Each tier's leaderboard in ``out/<tier>/`` (its figures drawn on ``jobs`` workers, 0 = one per core, or copied
    from the ``figures`` cache) and the
    tier map beside them (``tier_map.csv``, ``tier_pairs.csv``, ``tier_kendall.csv``, ``tier_map.md``,
    ``tier_map.png``, ``report.html``)."""
    out = Path(out)
    tiers = tier_map({tier: result.per_arm() for tier, result in results.items()})
    with output_dir(out, force) as tmp:
        for tier, result in results.items():
            write_outputs(result, tmp / tier, jobs=jobs, figures=figures)
        tiers.headline.to_csv(tmp / "tier_map.csv", index=False)
        tiers.pair.to_csv(tmp / "tier_pairs.csv", index=False)
        tiers.winners.to_csv(tmp / "tier_winners.csv", index=False)
        tiers.kendall.to_csv(tmp / "tier_kendall.csv", index=False)
        (tmp / "tier_map.md").write_text(tier_map_markdown(tiers))
        picture = heat_map(tiers, tmp / "tier_map.png")
        fmt = {"index": False, "border": 0, "na_rep": "n/a", "escape": True}
        first = next(iter(results.values()))
        parts = [
            "<!DOCTYPE html><html><head><meta charset='utf-8'><title>gmmcd tier map</title><style>",
            "body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em}",
            "table{border-collapse:collapse;margin:1em 0;font-size:14px}td,th{padding:.25em .6em;"
            "border-bottom:1px solid #ddd;text-align:right}th{background:#f3f3f3}img{max-width:100%}</style></head><body>",
            "<h1>gmmcd tier map</h1>",
            f"<p>{html.escape(first.description.split(' (tier ')[0])}; one leaderboard per hardware tier: "
            + ", ".join(f"<a href='{t}/report.html'>{html.escape(t)}</a>" for t in results) + ".</p>",
            image_tag(picture),
            "<h2>FP at 90 % TP (%) per tier</h2>", headline_table(tiers).to_html(**fmt),
            "<h2>Per tier</h2><ul>" + "".join(f"<li>{html.escape(s).replace('**', '')}</li>" for s in sentences(tiers))
            + "</ul>",
            "<h2>Kendall tau of the ranking between tiers</h2>", tiers.kendall.rename(columns=KENDALL_COLUMNS).to_html(
                **fmt, float_format="{:.3g}".format),
        ]
        for tier, result in results.items():
            table = result.table()
            parts += [f"<h2>Tier {html.escape(tier)}</h2>", readable(with_ci(table), columns_shown(table)).to_html(
                float_format=lambda v: f"{v:.3g}", index=False, border=0, na_rep="n/a")]
        (tmp / "report.html").write_text("\n".join(parts) + "\n</body></html>\n")
    return {name: out / name for name in ("tier_map.md", "tier_map.png", "report.html")}
