"""Issue 17's targets, read from a leaderboard's or a tier map's output directory.

    python benchmarks/beyond_paper_targets.py DIR

DIR is what ``gmmcd leaderboard`` wrote (one tier) or ``gmmcd leaderboard --tier all`` (a subdirectory per tier).
Per tier: the best detector registered before issue 17 (the lowest mean FP at 90 % TP among ``EARLIER``), and for
each row beyond the paper its paired difference to that detector and to half of it, over arms, with a 95 % bootstrap
CI (``eval.bench.tier_map.paired``, as the tier map's pairs), and its median delay beside the GMM's + 20 ms, at the
headline's 90 % TP and at 5 % FP (where the GMM's threshold is no longer in its noise).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from eval.bench.tier_map import paired
from eval.stats import mean_ci

EARLIER = ("TR", "Nom-f", "ID-f", "GMM", "GMM-bic", "GMM-cv", "TR-lp", "ID-f-lp", "GMM-lp")  # before issue 17
NEW = ("GMR", "GMR-cusum", "GMM-lp-adapt", "GMM-lp-release", "GMM-lp-decay")  # its unsupervised rows
DELAY_MARGIN_MS = 20.0


def verdict(low: float, high: float) -> str:
    return "lower" if high < 0 else "higher" if low > 0 else "not distinguishable"


def tier_rows(tier: str, directory: Path) -> list[dict]:
    per_arm = pd.read_csv(directory / "per_arm.csv")
    board = pd.read_csv(directory / "leaderboard.csv").set_index("detector")
    fp = per_arm.pivot(index="arm_seed", columns="detector", values="fp_at_tp90")
    best = fp[[d for d in EARLIER if d in fp]].mean().idxmin()
    rows = []
    for name in (d for d in NEW if d in fp):
        versus = paired(per_arm, name, best)
        d, d_low, d_high = versus["mean_diff"], versus["ci_low"], versus["ci_high"]
        h, h_low, h_high = mean_ci((fp[name] - fp[best] / 2).to_numpy())  # paired's difference, to half of best
        rows.append({"tier": tier, "arms": len(fp), "row": name, "FP %": 100 * fp[name].mean(), "best earlier": best,
                     "its FP %": 100 * fp[best].mean(),
                     "row - best (points)": f"{100 * d:+.2f} [{100 * d_low:+.2f}, {100 * d_high:+.2f}]",
                     "vs best": verdict(d_low, d_high),
                     "row - best / 2 (points)": f"{100 * h:+.2f} [{100 * h_low:+.2f}, {100 * h_high:+.2f}]",
                     "halved": h_high < 0,
                     "delay ms (GMM + 20)": f"{board.loc[name, 'median_delay_ms']:.0f} "
                                            f"({board.loc['GMM', 'median_delay_ms'] + DELAY_MARGIN_MS:.0f})",
                     "delay ms @FP5 (GMM + 20)": f"{board.loc[name, 'median_delay_ms_fp5']:.0f} "
                                                 f"({board.loc['GMM', 'median_delay_ms_fp5'] + DELAY_MARGIN_MS:.0f})"})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("directory", type=Path)
    args = parser.parse_args()
    if (args.directory / "leaderboard.csv").exists():
        tiers = {pd.read_csv(args.directory / "per_arm.csv")["tier"].iloc[0]: args.directory}
    else:
        tiers = {d.name: d for d in sorted(args.directory.iterdir()) if (d / "leaderboard.csv").exists()}
    rows = [row for tier, directory in tiers.items() for row in tier_rows(tier, directory)]
    print(pd.DataFrame(rows).to_markdown(index=False, floatfmt=".2f"))


if __name__ == "__main__":
    main()
