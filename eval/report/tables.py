"""The leaderboard's tables for readers: the columns shown, their headings, rates in %, the CI as text, Markdown."""

from __future__ import annotations

import html

import numpy as np
import pandas as pd

from eval.bench.leaderboard import MIN_ARMS_TO_RANK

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
    """The warning for a leaderboard of fewer arms than its statistics need."""
    arms = int(table.arms.max()) if len(table) else 0
    return (f"Too small to rank: {arms} arm(s), below the {MIN_ARMS_TO_RANK} the statistics need; "
            "the CIs (n/a below 3 arms) show how little it resolves.")


def observable_headline(table: pd.DataFrame) -> bool:
    """Whether the table's headline counts observable collision time only (it then has ``fp_at_tp90_all``)."""
    return "fp_at_tp90_all" in table.columns


def columns_shown(table: pd.DataFrame) -> list[str]:
    """The columns a reader sees, for the table's kind of headline."""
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


def components_summary(components: pd.DataFrame) -> pd.DataFrame:
    """Per mixture detector and joint: the median number of components over arms, and its range."""
    if not len(components):
        return components
    joints = [c for c in components.columns if c.startswith("joint")]
    rows = []
    for name, g in components.groupby("detector", sort=False):
        rows.append({"detector": name, **{j: f"{int(np.median(g[j]))} [{g[j].min()}-{g[j].max()}]" for j in joints}})
    return pd.DataFrame(rows)
