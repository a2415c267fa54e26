"""Leaderboard outputs: CSVs, Markdown, ROC plots, the critical-difference diagram and the paper's
figures (PNG), and one self-contained HTML report.

Everything is written to a temporary directory beside ``out`` and moved into place at the end
(``eval.output_dir``), so an interrupted or failed run never leaves a half-written output
directory, and a file gmmcd did not write is never deleted.
"""

from __future__ import annotations

import base64
import html
import re
from collections.abc import Callable, Sequence
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from detectors.base import sample_scores
from eval import stats
from eval.bench.leaderboard import MIN_ARMS_TO_RANK, LeaderboardResult
from eval.output_dir import output_dir
from eval.parallel import parallel_map
from eval.report import paper_figures
from eval.scoring.metrics import TARGET_TP, Roc

TPR_GRID = paper_figures.TPR_GRID
COLUMNS_SHOWN = ["detector", "track", "rank", "group", "fp_at_tp90", "fp_at_tp90_ci", "tp_at_fp5", "auc",
                 "fp_at_tp90_observable", "median_delay_ms", "event_recall", "false_alarms_per_min",
                 "event_recall_fp5", "median_delay_ms_fp5"]
# With the headline on observable collision time (bench-v2): the paper's figure over all collision time beside it.
COLUMNS_SHOWN_OBSERVABLE = ["detector", "track", "rank", "group", "fp_at_tp90", "fp_at_tp90_ci", "fp_at_tp90_all",
                            "tp_at_fp5", "auc", "median_delay_ms", "event_recall", "false_alarms_per_min",
                            "event_recall_fp5", "median_delay_ms_fp5"]

# Column headings for readers, and the columns that are rates (shown in %).
LABELS = {"arm_seed": "arm", "fp_at_tp90": "FP@TP90 %", "fp_at_tp90_ci": "95 % CI", "fp_at_tp90_std": "± over arms",
          "tp_at_fp5": "TP@FP5 %", "auc": "AUC", "median_delay_ms": "median delay ms",
          "event_recall": "event recall %", "false_alarms_per_min": "false alarms /min",
          "event_recall_fp5": "recall @FP5 %", "median_delay_ms_fp5": "delay ms @FP5", "kind": "push kind",
          "target": "pushed link", "collision_s": "collision time s", "tp_rate": "TP %", "fp_rate": "FP %",
          "threshold_tp90": "threshold", "fp_at_tp90_observable": "FP@TP90 observable %",
          "observable_share": "observable %", "detector_a": "a", "detector_b": "b", "mean_diff": "a - b",
          "ci_low": "CI low", "ci_high": "CI high", "p_value": "Wilcoxon p", "p_holm": "Holm p",
          "fp_at_tp90_all": "FP@TP90 all time %", "auc_all": "AUC all time"}
RATES = {"fp_at_tp90", "fp_at_tp90_std", "tp_at_fp5", "event_recall", "event_recall_fp5", "tp_rate", "fp_rate",
         "fp_at_tp90_observable", "observable_share", "fp_at_tp90_all"}
PER_ARM_SHOWN = ["arm_seed", "detector", "fp_at_tp90", "tp_at_fp5", "auc", "event_recall", "median_delay_ms",
                 "false_alarms_per_min"]
PAIR_COLUMNS = ["detector_a", "detector_b", "mean_diff", "ci_low", "ci_high", "p_value", "p_holm"]
PAPER = "GMM"  # the detector Fig. 4 shows; Nom-f / ID-f give its friction curves
ARMS_NAMED = 10  # a detector's ROC plot names each arm up to this many (matplotlib's default cycle has 10 colours)


def slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", name).strip("_").lower()


def readable(frame: pd.DataFrame, columns: list[str] | None = None) -> pd.DataFrame:
    """``frame``'s ``columns`` (default all) with rates in % and headings for readers."""
    shown = frame[columns if columns is not None else list(frame.columns)].copy()
    for c in RATES & set(shown.columns):
        shown[c] = 100 * shown[c]
    return shown.rename(columns=LABELS)


def with_ci(table: pd.DataFrame) -> pd.DataFrame:
    """The table with its FP@TP90 CI as one text column (in %)."""
    def text(low: float, high: float) -> str:
        return "n/a" if np.isnan(low) else f"[{100 * low:.1f}, {100 * high:.1f}]"
    return table.assign(fp_at_tp90_ci=[text(lo, hi) for lo, hi in zip(table.fp_at_tp90_ci_low, table.fp_at_tp90_ci_high)])


def too_small(table: pd.DataFrame) -> str:
    arms = int(table.arms.max()) if len(table) else 0
    return (f"Too small to rank: {arms} arm(s), below the {MIN_ARMS_TO_RANK} the statistics need; "
            "the CIs (n/a below 3 arms) show how little it resolves.")


def observable_headline(table: pd.DataFrame) -> bool:
    """Whether the table's headline counts observable collision time only (it then has ``fp_at_tp90_all``)."""
    return "fp_at_tp90_all" in table.columns


def columns_shown(table: pd.DataFrame) -> list[str]:
    return COLUMNS_SHOWN_OBSERVABLE if observable_headline(table) else COLUMNS_SHOWN


def headline_note(table: pd.DataFrame) -> str:
    """What the headline counts, with the observable share of the collision time, for an observable headline."""
    if not observable_headline(table) or not len(table):
        return ""
    return (f"FP@TP90 counts observable collision time only ({100 * table.observable_share.mean():.1f} % of all "
            "collision time: some joint's true external torque above its collision-free residual spread); "
            "FP@TP90 all time counts every collision sample, as the paper did.")


def headline_paragraph(table: pd.DataFrame) -> str:
    """The report's explanation of the table's figures (HTML), for the table's kind of headline."""
    common = ("the threshold chosen per arm, averaged over arms, with its 95 % bootstrap CI over arms; TP@FP5 is the "
              "TP rate at 5 % FP. <b>rank</b>: 1 + the number of detectors significantly better (Holm-adjusted "
              "Wilcoxon signed-rank over arms, p < 0.05); detectors sharing a <b>group</b> letter cannot be told "
              "apart. ")
    if observable_headline(table):
        return ("Headline: FP rate at 90 % TP rate of the duration-weighted ROC (Eq. 14) with only observable "
                "collision time positive (unobservable collision time in neither class), " + common
                + html.escape(headline_note(table)) + " Event figures use the 90 % TP threshold: a push is detected "
                "when the alarm is on while its force is observable; the delay runs from the first observable sample.")
    return ("Headline: FP rate at 90 % TP rate of the duration-weighted ROC (Eq. 14), " + common
            + "FP@TP90 observable: the same with only the collision time whose true joint torque exceeds the "
            "residual's collision-free spread counting as positive. Event figures use the 90 % TP threshold: a push "
            "is detected when the alarm is on while it holds the force above 1.5 N; the delay runs from that onset.")


def markdown_table(table: pd.DataFrame, can_rank: bool = True) -> str:
    """The leaderboard as a Markdown table (rates in %; "n/a" where a figure does not apply, such as a
    spread over a single arm or a delay without detected pushes), saying above it what an observable
    headline counts and if it is too small to rank."""
    shown = readable(with_ci(table), columns_shown(table))
    body = shown.astype(object).where(shown.notna(), None).to_markdown(index=False, floatfmt=".3g", missingval="n/a")
    above = [line for line in (headline_note(table), "" if can_rank else too_small(table)) if line]
    return "\n\n".join([*above, body])


def mean_roc(rocs: Sequence[Roc]) -> np.ndarray:
    """FP rate averaged over arms at each TP rate of ``TPR_GRID`` (vertical averaging) of ``rocs`` (one per arm)."""
    return paper_figures.fp_on_grid(rocs).mean(axis=0)


def detector_rocs(result: LeaderboardResult, name: str) -> dict[int, Roc]:
    """Each arm's ROC of detector ``name``."""
    return {arm: ev.roc for (d, arm), ev in result.evaluations.items() if d == name}


def plot_roc(name: str, benchmark: str, rocs: dict[int, Roc], mean: np.ndarray, path: Path) -> None:
    """One detector's ROC on every arm (``rocs``: arm -> ROC) and their ``mean`` (``mean_roc``)."""
    fig = Figure(figsize=(5, 5))
    ax = fig.subplots()
    # past ARMS_NAMED arms a colour per arm repeats and a legend entry per arm covers the plot: one grey for all
    named = len(rocs) <= ARMS_NAMED
    for k, (arm, roc) in enumerate(rocs.items()):
        label = f"arm {arm}" if named else (f"each of the {len(rocs)} arms" if k == 0 else None)
        ax.plot(roc.fpr, roc.tpr, lw=0.8, alpha=0.5, label=label, **({} if named else {"color": "0.55"}))
    ax.plot(mean, TPR_GRID, color="k", lw=2, label="mean over arms")
    ax.axhline(TARGET_TP, color="0.6", ls="--", lw=0.8)
    ax.plot([0, 1], [0, 1], color="0.8", lw=0.8)
    ax.set(xlabel="FP rate (by duration)", ylabel="TP rate (by duration)", title=f"{name}: ROC on {benchmark}",
           xlim=(0, 1), ylim=(0, 1))
    ax.legend(loc="lower right", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)


def plot_all(benchmark: str, mean_rocs: dict[str, np.ndarray], path: Path) -> None:
    """Every detector's mean ROC over arms (``mean_rocs``: name -> FP rates on ``TPR_GRID``), in table order."""
    fig = Figure(figsize=(5.5, 5))
    ax = fig.subplots()
    # matplotlib's default cycle has 10 colours and the registry more rows: past ten, the colours come round
    # again dashed, so that no two curves look alike
    for k, (name, fpr) in enumerate(mean_rocs.items()):
        ax.plot(fpr, TPR_GRID, lw=1.8, label=name, color=f"C{k % 10}", ls="-" if k < 10 else "--")
    ax.axhline(TARGET_TP, color="0.6", ls="--", lw=0.8)
    ax.plot([0, 1], [0, 1], color="0.8", lw=0.8)
    ax.set(xlabel="FP rate (by duration)", ylabel="TP rate (by duration)",
           title=f"ROC, mean over arms ({benchmark})", xlim=(0, 1), ylim=(0, 1))
    ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=90)


def components_summary(components: pd.DataFrame) -> pd.DataFrame:
    """Per mixture detector and joint: the median number of components over arms, and its range."""
    if not len(components):
        return components
    joints = [c for c in components.columns if c.startswith("joint")]
    rows = []
    for name, g in components.groupby("detector", sort=False):
        rows.append({"detector": name, **{j: f"{int(np.median(g[j]))} [{g[j].min()}-{g[j].max()}]" for j in joints}})
    return pd.DataFrame(rows)


def paper_figure_tasks(result: LeaderboardResult, out: Path) -> dict[str, Callable[[], Path]]:
    """Figs. 4-6 of the paper from this run, each a call that draws it (for a pool): Fig. 4 and 5 on its first
    arm, Fig. 6 over all arms."""
    tasks = {"fig6": partial(paper_figures.fig6_roc_band,
                             {d: list(detector_rocs(result, d).values()) for d in result.detectors},
                             out / "fig6_roc_band.png")}
    if not result.arms:  # scored on a log: no arm data to draw from
        return tasks
    arm = result.arm_seeds[0]
    evaluations = {d: ev for (d, a), ev in result.evaluations.items() if a == arm}
    fit, test = result.arm_data(arm)
    if PAPER in evaluations:
        identified = evaluations["ID-f"].model if "ID-f" in evaluations else None
        tasks["fig4"] = partial(paper_figures.fig4_mixtures, fit, evaluations[PAPER].model,
                                out / "fig4_mixtures.png", identified=identified)
    tasks["fig5"] = partial(fig5_of_models, test, {d: ev.model for d, ev in evaluations.items()},
                            {d: ev.threshold for d, ev in evaluations.items()}, out / "fig5_window.png")
    return tasks


def fig5_of_models(test: pd.DataFrame, models: dict[str, object], thresholds: dict[str, float], path: Path) -> Path:
    """Fig. 5 of fitted ``models`` on ``test``: their scores are computed where the figure is drawn."""
    return paper_figures.fig5_window(test, {d: sample_scores(m, test) for d, m in models.items()}, thresholds, path)


def paper_figure_paths(result: LeaderboardResult, out: Path) -> dict[str, Path]:
    """Figs. 4-6 of the paper from this run, drawn in this process."""
    return {name: task() for name, task in paper_figure_tasks(result, out).items()}


def _draw(task: Callable[[], Any]) -> Any:
    """Run one drawing task (a module-level function for the pool)."""
    return task()


def image_tag(path: Path) -> str:
    """An <img> with the PNG at ``path`` inlined (the report is one self-contained file)."""
    data = base64.b64encode(path.read_bytes()).decode()
    return f'<img alt="{html.escape(path.stem)}" src="data:image/png;base64,{data}">'


def _wide_image(path: Path) -> str:
    return image_tag(path).replace("<img ", '<img class="wide" ', 1)


def html_report(result: LeaderboardResult, table: pd.DataFrame, images: dict[str, Path], figures: dict[str, Path],
                by_kind: pd.DataFrame, by_target: pd.DataFrame) -> str:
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


def write_outputs(result: LeaderboardResult, out: str | Path, force: bool = False, jobs: int = 1) -> dict[str, Path]:
    """Write every output into ``out`` (replacing an earlier run's; see ``eval.output_dir`` for
    ``force`` and what is refused), the figures drawn on ``jobs`` workers (0 = one per core), and return the main
    files."""
    out = Path(out)
    with output_dir(out, force) as tmp:
        table = result.table()
        names = list(table.detector)
        table.to_csv(tmp / "leaderboard.csv", index=False)
        (tmp / "leaderboard.md").write_text(markdown_table(table, result.can_rank) + "\n")
        result.per_arm().to_csv(tmp / "per_arm.csv", index=False)
        result.pairwise.to_csv(tmp / "pairwise.csv", index=False)
        result.chosen_components().to_csv(tmp / "components.csv", index=False)
        result.false_alarm_joints().to_csv(tmp / "false_alarm_joints.csv", index=False)
        by_kind, by_target = result.breakdown("kind"), result.breakdown("target")
        by_kind.to_csv(tmp / "by_kind.csv", index=False)
        by_target.to_csv(tmp / "by_target.csv", index=False)
        pd.concat([ev.events.assign(detector=d, arm_seed=a) for (d, a), ev in result.evaluations.items()],
                  ignore_index=True).to_csv(tmp / "events.csv", index=False)
        # every figure is independent of the others: drawn side by side on the workers
        images = {"cd": tmp / "cd_diagram.png", "all": tmp / "roc_all.png",
                  **{name: tmp / f"roc_{slug(name)}.png" for name in names}}
        rocs = {name: detector_rocs(result, name) for name in names}
        means = {name: mean_roc(list(r.values())) for name, r in rocs.items()}  # once: the overlay and each plot
        tasks = {"cd": partial(stats.cd_diagram, result.ranks(), result.pairwise, images["cd"], label="FP at 90 % TP"),
                 "all": partial(plot_all, result.name, means, images["all"]),
                 **{name: partial(plot_roc, name, result.name, rocs[name], means[name], images[name]) for name in names}}
        paper = paper_figure_tasks(result, tmp)  # the slowest first, so that no worker is left with one at the end
        drawn = parallel_map(_draw, [(task,) for task in (*paper.values(), *tasks.values())], jobs)
        figures = dict(zip(paper, drawn))
        (tmp / "report.html").write_text(html_report(result, table, images, figures, by_kind, by_target))
    return {name: out / name for name in ("leaderboard.csv", "leaderboard.md", "report.html")}
