"""The leaderboard's self-contained HTML report: the tables, the statistics and every figure inlined."""

from __future__ import annotations

import base64
import html
from pathlib import Path

import numpy as np
import pandas as pd

from eval.bench.leaderboard import LeaderboardResult
from eval.report.tables import (
    PAIR_COLUMNS,
    PER_ARM_SHOWN,
    columns_shown,
    components_summary,
    headline_paragraph,
    readable,
    too_small,
    with_ci,
)


def image_tag(path: Path) -> str:
    """An <img> with the PNG at ``path`` inlined (the report is one self-contained file)."""
    data = base64.b64encode(path.read_bytes()).decode()
    return f'<img alt="{html.escape(path.stem)}" src="data:image/png;base64,{data}">'


def _wide_image(path: Path) -> str:
    return image_tag(path).replace("<img ", '<img class="wide" ', 1)


def html_report(result: LeaderboardResult, table: pd.DataFrame, images: dict[str, Path], figures: dict[str, Path],
                by_kind: pd.DataFrame, by_target: pd.DataFrame) -> str:
    """The whole report as one page: the leaderboard, its statistics, every figure (``images``: the CD diagram and
    the ROC plots; ``figures``: the paper's) and the breakdowns by push kind, pushed link and arm."""
    fmt = {"float_format": lambda v: f"{v:.3g}", "index": False, "border": 0, "na_rep": "n/a"}
    statistic, p = result.friedman()
    pairs = result.pairwise
    fp_pairs = pairs[pairs.metric == "fp_at_tp90"].copy()
    for c in ("mean_diff", "ci_low", "ci_high"):
        fp_pairs[c] = 100 * fp_pairs[c]
    joints = result.false_alarm_joints()
    components = components_summary(result.chosen_components())
    parts = [
        "<!DOCTYPE html><html><head><meta charset='utf-8'><title>gmmcd leaderboard</title><style>",
        "body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em}",
        # headers wrap (the leaderboard has 14 columns), cells do not: the table stays within the page
        "table{border-collapse:collapse;margin:1em 0;font-size:13px}td,th{padding:.25em .5em;"
        "border-bottom:1px solid #ddd;text-align:right}td{white-space:nowrap}"
        "th{background:#f3f3f3;vertical-align:bottom}img{max-width:48%;margin:.3em}"
        "img.wide{max-width:100%}.warn{background:#fff3cd;padding:.5em 1em}</style></head><body>",
        f"<h1>gmmcd leaderboard: {html.escape(result.name)}</h1>",
        f"<p>{html.escape(result.description)}.</p>",
        "" if result.can_rank else f"<p class='warn'>{html.escape(too_small(table))}</p>",
        f"<p>{headline_paragraph(table)}</p>",
        readable(with_ci(table), columns_shown(table)).to_html(**fmt),
        f"<p>Friedman test over all detectors (FP@TP90, {len(result.arm_seeds)} arms): "
        + (f"chi-square {statistic:.1f}, p = {p:.2g}.</p>" if np.isfinite(statistic) else "not defined here.</p>"),
        "<h2>Critical-difference diagram</h2>", _wide_image(images["cd"]),
        "<h2>Paired differences (FP@TP90, points)</h2>",
        "<p>a - b over the same arms, with its 95 % bootstrap CI; where the CI includes 0 the two are not "
        "distinguishable. TP@FP5 pairs are in pairwise.csv.</p>",
        readable(fp_pairs, PAIR_COLUMNS).to_html(**fmt),
        "<h2>The paper's figures from this run</h2>",
        *(_wide_image(figures[k]) for k in ("fig4", "fig5", "fig6") if k in figures),
        "<h2>ROC curves</h2>", *(image_tag(p) for k, p in images.items() if k != "cd"),
    ]
    if len(components):
        parts += ["<h2>Mixture components per joint (median [range] over arms)</h2>", components.to_html(**fmt)]
    if len(joints):
        shares = joints.copy()
        shares[shares.columns[1:]] = 100 * shares[shares.columns[1:]]
        parts += ["<h2>Where the false alarms come from</h2>",
                  "<p>Share of each detector's false-positive time (%) in which a joint's own score is above the "
                  "threshold, mean over arms (a sample can count for several joints).</p>", shares.to_html(**fmt)]
    parts += [
        "<h2>By push kind (pooled over arms)</h2>", readable(by_kind).to_html(**fmt) if len(by_kind) else "<p>none</p>",
        "<h2>By pushed link (pooled over arms)</h2>",
        readable(by_target).to_html(**fmt) if len(by_target) else "<p>none</p>",
        "<h2>Per arm</h2>", readable(result.per_arm(), PER_ARM_SHOWN).to_html(**fmt),
        "</body></html>",
    ]
    return "\n".join(parts)
