"""Leaderboard outputs: CSVs, Markdown, ROC plots, the critical-difference diagram and the paper's
figures (PNG), and one self-contained HTML report, written whole into one directory.

Everything is written to a temporary directory beside ``out`` and moved into place at the end
(``eval.output_dir``), so an interrupted or failed run never leaves a half-written output
directory, and a file gmmcd did not write is never deleted. The tables' formatting is ``eval.report.tables``,
the ROC plots ``eval.report.roc_plots``, the HTML ``eval.report.html_report``.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from functools import partial
from pathlib import Path

import pandas as pd

from detectors.base import sample_scores
from eval import stats
from eval.bench.leaderboard import LeaderboardResult
from eval.output_dir import output_dir
from eval.report import paper_figures
from eval.report.figure_cache import draw_all
from eval.report.html_report import html_report
from eval.report.roc_plots import detector_rocs, mean_roc, plot_all, plot_roc
from eval.report.tables import markdown_table

PAPER = "GMM"  # the detector Fig. 4 shows; Nom-f / ID-f give its friction curves


def slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", name).strip("_").lower()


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


def write_outputs(result: LeaderboardResult, out: str | Path, force: bool = False, jobs: int = 1,
                  figures: Path | None = None) -> dict[str, Path]:
    """Write every output into ``out`` (replacing an earlier run's; see ``eval.output_dir`` for
    ``force`` and what is refused), the figures drawn on ``jobs`` workers (0 = one per core) or copied from the
    ``figures`` cache directory (``eval.report.figure_cache``; None: all drawn), and return the main files."""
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
        drawn = draw_all([*paper.values(), *tasks.values()], figures, jobs)
        figures = dict(zip(paper, drawn))
        (tmp / "report.html").write_text(html_report(result, table, images, figures, by_kind, by_target))
    return {name: out / name for name in ("leaderboard.csv", "leaderboard.md", "report.html")}
