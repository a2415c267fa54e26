"""The tier map: per-tier headlines, the paired GMM - TR difference, winners and the Kendall tau between tiers, on
hand-built per-arm frames checked against scipy; its report; bench-v2 on tiers; `gmmcd leaderboard --tier all`."""

import re

import numpy as np
import pandas as pd
import pytest
from scipy.stats import bootstrap, kendalltau

import eval.bench.specs
import gmmcd_env.sim.tiers
from eval import BenchmarkSpec
from eval.bench.rollouts import cache_path
from eval.bench.tier_map import paired, tier_map
from eval.cli.main import main
from eval.report.tier_map import sentences, tier_map_markdown
from eval.stats import mean_ci
from gmmcd_env.tasks.pushes import PAPER_PROTOCOL
from tests.support.images import PNG_MAGIC

ARMS = 8
RNG = np.random.default_rng(14)
BASE = 0.4 + 0.05 * RNG.standard_normal(ARMS)  # TR's FP@TP90 per arm
TIGHT = 0.01 * RNG.standard_normal(ARMS)  # small per-arm noise around a consistent difference: its CI excludes 0
MIXED = np.array([0.03, -0.02, 0.01, -0.04, 0.02, -0.01, 0.03, -0.01])  # differences of both signs, mean +0.00125
# Per tier, each detector's per-arm values, and what the design makes of them:
#   alpha: GMM < TR < LP, GMM - TR resolved (GMM better), the winner GMM resolved over TR
#   beta:  LP far ahead (resolved), GMM - TR of both signs: not distinguishable
#   gamma: alpha's order reversed (LP < TR < GMM): LP's lead over TR of both signs (not distinguishable), GMM - TR
#          resolved (GMM worse)
#   delta: all three within noise: the lead and GMM - TR both not distinguishable
VALUES = {
    "alpha": {"GMM": BASE - 0.08 + TIGHT, "TR": BASE, "LP": BASE + 0.1 + TIGHT[::-1]},
    "beta": {"GMM": BASE + MIXED, "TR": BASE, "LP": BASE - 0.2 + TIGHT},
    "gamma": {"GMM": BASE + 0.06 + TIGHT, "TR": BASE, "LP": BASE - MIXED},
    "delta": {"GMM": BASE + MIXED, "TR": BASE, "LP": BASE + MIXED[::-1] - 0.002},
}
LEAD_RESOLVED = {"alpha": True, "beta": True, "gamma": False, "delta": False}
PAIR_RESOLVED = {"alpha": True, "beta": False, "gamma": True, "delta": False}


def per_arm_frames() -> dict[str, pd.DataFrame]:
    """Tier -> rows of (arm_seed, detector, fp_at_tp90), shuffled (the map must pair by arm_seed, not row order)."""
    out = {}
    for k, (tier, detectors) in enumerate(VALUES.items()):
        rows = [{"arm_seed": 10 + arm, "detector": d, "fp_at_tp90": float(v[arm]), "track": "paper"}
                for d, v in detectors.items() for arm in range(ARMS)]
        out[tier] = pd.DataFrame(rows).sample(frac=1.0, random_state=k).reset_index(drop=True)
    return out


def scipy_ci(values: np.ndarray) -> tuple[float, float, float]:
    """Mean and the 95 % BCa bootstrap CI of 10 000 resamples, random_state 0, straight from scipy."""
    ci = bootstrap((values,), np.mean, confidence_level=0.95, n_resamples=10_000, method="BCa",
                   random_state=0).confidence_interval
    return float(np.mean(values)), float(ci.low), float(ci.high)


@pytest.fixture(scope="module")
def tiers():
    return tier_map(per_arm_frames())


def test_headline_per_tier_and_detector(tiers):
    """Each tier's row of each detector holds its mean over the 8 arms and eval.stats.mean_ci's CI of the values in
    arm order, whatever the frame's row order."""
    # Catches values taken in row order (the bootstrap's CI depends on the order of its sample), a mean over the
    # wrong tier's rows, or a detector dropped.
    h = tiers.headline.set_index(["tier", "detector"])
    assert len(h) == 4 * 3 and set(h.arms) == {ARMS}
    for tier, detectors in VALUES.items():
        for detector, values in detectors.items():
            row = h.loc[(tier, detector)]
            assert row.fp_at_tp90 == pytest.approx(np.mean(values), abs=1e-15)
            assert (row.ci_low, row.ci_high) == mean_ci(values)[1:]
            assert row.ci_low < row.fp_at_tp90 < row.ci_high


def test_gmm_minus_tr_is_scipy_s_paired_bootstrap(tiers):
    """The GMM - TR row of each tier: the mean of the per-arm differences and scipy.stats.bootstrap's BCa CI of them
    (10 000 resamples, random_state 0, 95 %); resolved exactly where that CI excludes 0."""
    # Catches an unpaired difference (difference of the two means' CIs), the pair taken the wrong way round (TR - GMM),
    # or resolved read off the mean's sign.
    pair = tiers.pair.set_index("tier")
    assert list(pair.index) == list(VALUES) and set(pair.a) == {"GMM"} and set(pair.b) == {"TR"}
    for tier, detectors in VALUES.items():
        mean, low, high = scipy_ci(detectors["GMM"] - detectors["TR"])
        row = pair.loc[tier]
        assert row.mean_diff == pytest.approx(mean, abs=1e-15)
        assert (row.ci_low, row.ci_high) == pytest.approx((low, high), abs=1e-15)
        assert row.half_width == pytest.approx((high - low) / 2, abs=1e-15)
        assert row.resolved == (high < 0 or low > 0) == PAIR_RESOLVED[tier]


def test_paired_drops_arms_one_detector_lacks():
    """paired() pairs by arm: an arm TR lacks drops out of the difference (7 differences, not 8 misaligned ones)."""
    frame = per_arm_frames()["alpha"]
    frame = frame[~((frame.detector == "TR") & (frame.arm_seed == 10))]
    values = VALUES["alpha"]
    result = paired(frame, "GMM", "TR")
    assert (result["mean_diff"], result["ci_low"], result["ci_high"]) == pytest.approx(
        scipy_ci(values["GMM"][1:] - values["TR"][1:]), abs=1e-15)


def test_winner_is_the_lowest_mean_with_the_runner_up_s_paired_ci(tiers):
    """Per tier the winner is the detector of the lowest mean, the runner-up the next, and the lead is the paired
    bootstrap CI of winner - runner-up, resolved where it excludes 0."""
    # Catches the highest mean taken as the best (the metric is an FP rate), the runner-up's own CI in place of the
    # paired one, or the GMM - TR pair reported as the lead whoever wins.
    winners = tiers.winners.set_index("tier")
    for tier, detectors in VALUES.items():
        order = sorted(detectors, key=lambda d: np.mean(detectors[d]))
        row = winners.loc[tier]
        assert (row.best, row.runner_up) == (order[0], order[1])
        assert row.fp_at_tp90 == pytest.approx(np.mean(detectors[order[0]]), abs=1e-15)
        mean, low, high = scipy_ci(detectors[order[0]] - detectors[order[1]])
        assert (row.mean_diff, row.ci_low, row.ci_high) == pytest.approx((mean, low, high), abs=1e-15)
        assert mean < 0
        assert row.resolved == (high < 0) == LEAD_RESOLVED[tier]
    assert list(winners.best) == ["GMM", "LP", "LP", "LP"]


def test_kendall_tau_between_tiers(tiers):
    """Every pair of tiers has scipy.stats.kendalltau of the detectors' mean vectors (aligned by detector), with its
    p-value; gamma reverses alpha's order, tau = -1; a tier against itself would be +1."""
    # Catches means aligned by position in each tier's own order (tau = +1 always), or a tau over arms.
    means = {tier: {d: np.mean(v) for d, v in detectors.items()} for tier, detectors in VALUES.items()}
    detectors = sorted(VALUES["alpha"])
    kendall = tiers.kendall.set_index(["tier_a", "tier_b"])
    assert len(kendall) == 6 and set(kendall.detectors) == {3}
    for a, b in kendall.index:
        tau, p = kendalltau([means[a][d] for d in detectors], [means[b][d] for d in detectors])
        assert kendall.loc[(a, b), "tau"] == pytest.approx(tau, abs=1e-15)
        assert kendall.loc[(a, b), "p_value"] == pytest.approx(p, abs=1e-15)
    assert kendall.loc[("alpha", "gamma"), "tau"] == -1.0
    alone = tier_map({"alpha": per_arm_frames()["alpha"], "again": per_arm_frames()["alpha"]})
    assert alone.kendall.tau.tolist() == [1.0]


def test_sentences_and_markdown_say_not_distinguishable_where_the_ci_includes_zero(tiers):
    """One sentence per tier, naming it: "not distinguishable" once for a lead whose CI includes 0 and once for such a
    GMM - TR difference, "resolved" and "the GMM is better / worse" otherwise; the markdown holds every tier (in
    the headline table, the pair table and the sentences) and no other "not distinguishable"."""
    # Catches a verdict read off the mean's sign, the lead's verdict used for GMM - TR, or a tier left out.
    said = sentences(tiers)
    assert len(said) == len(VALUES)
    for text, tier in zip(said, VALUES):
        assert text.startswith(f"**{tier}**:")
        expected = (not LEAD_RESOLVED[tier]) + (not PAIR_RESOLVED[tier])
        assert text.count("not distinguishable") == expected, text
        assert ("(resolved)" in text) == LEAD_RESOLVED[tier]
        if PAIR_RESOLVED[tier]:
            gmm_better = np.mean(VALUES[tier]["GMM"] - VALUES[tier]["TR"]) < 0
            assert ("the GMM is better" if gmm_better else "the GMM is worse") in text
    markdown = tier_map_markdown(tiers)
    for tier in VALUES:
        assert len(re.findall(rf"\b{tier}\b", markdown)) >= 3, tier  # headline column, pair row, its sentence
        assert f"- **{tier}**:" in markdown
    assert markdown.count("not distinguishable") == sum(s.count("not distinguishable") for s in said) == 4


def test_a_lead_below_a_point_is_shown_to_two_decimals(tiers):
    """A winner ahead by tenths of a point shows its lead to 0.01 points (to 0.1 its CI read "0.1 [0.1, 0.1]"); a lead
    of points, to 0.1."""
    winners = tiers.winners.set_index("tier")
    shown = {}
    for tier, text in zip(VALUES, sentences(tiers)):
        lead = re.search(r"ahead of \S+ by (-?[\d.]+) \[", text).group(1)
        shown[tier] = len(lead.split(".")[1])
        assert shown[tier] == (2 if abs(100 * winners.loc[tier, "mean_diff"]) < 1 else 1), text
    assert set(shown.values()) == {1, 2}  # the design holds both kinds of lead


def test_markdown_without_the_gmm_tr_pair():
    """Detectors without the GMM - TR pair: no pair rows, the winners' sentences, and the markdown still written."""
    tiers = tier_map({tier: frame[frame.detector != "GMM"] for tier, frame in per_arm_frames().items()})
    assert len(tiers.pair) == 0 and len(sentences(tiers)) == len(VALUES)
    assert all(f"- **{tier}**:" in tier_map_markdown(tiers) for tier in VALUES)


def test_bench_v2_and_its_tiers(tmp_path):
    """bench-v2 (the default) and bench-v2-quick push with PAPER_PROTOCOL on tier paper and head on observable time;
    with_tier keeps everything but the tier and the name, whose every run then carries the tier (other cache files)."""
    # Catches with_tier stacking names ("(tier hobby) (tier fine)"), dropping the push protocol from env, or runs
    # that lose the tier (every tier would read the paper's rollouts).
    specs = eval.bench.specs.BENCHMARKS
    assert eval.bench.specs.DEFAULT_BENCHMARK == "bench-v2"
    for name, arms in (("bench-v2", 32), ("bench-v2-quick", 3)):
        spec = specs[name]
        assert len(spec.arm_seeds) == arms and spec.headline == "observable"
        assert spec.env == {"pushes": PAPER_PROTOCOL, "tier": "paper"}
    base = specs["bench-v2-quick"]
    hobby = base.with_tier("fine").with_tier("hobby")
    assert hobby.name == "bench-v2-quick (tier hobby)" and hobby.env == {"pushes": PAPER_PROTOCOL, "tier": "hobby"}
    assert (hobby.arm_seeds, hobby.headline, hobby.fit_seconds, hobby.test_seconds) == (
        base.arm_seeds, base.headline, base.fit_seconds, base.test_seconds)
    for paper_arm, hobby_arm in zip(base.arms(), hobby.arms()):
        for paper_run, hobby_run in zip((*paper_arm.fit, *paper_arm.test), (*hobby_arm.fit, *hobby_arm.test)):
            assert hobby_run.kwargs() == {**paper_run.kwargs(), "tier": "hobby"}
            assert cache_path(hobby_run, tmp_path) != cache_path(paper_run, tmp_path)
    assert "tier hobby" in hobby.describe()


def test_each_tier_runs_on_the_arms_sized_for_it():
    """bench-v2's tiers run on their own numbers of arms (sized for the GMM - TR CI, see eval.bench.specs), the
    first ones, so that every tier shares its first arms with the others; --arms N caps every tier at N."""
    v2 = eval.bench.specs.BENCHMARKS["bench-v2"]
    sizes = {tier: len(v2.with_tier(tier).arm_seeds) for tier in ("paper", "fine", "worn", "hobby")}
    assert sizes == dict(v2.tier_arms) and sizes["paper"] == len(v2.arm_seeds)
    assert all(v2.with_tier(tier).arm_seeds == tuple(range(n)) for tier, n in sizes.items())
    capped = v2.with_arms(16)
    assert {tier: len(capped.with_tier(tier).arm_seeds) for tier in sizes} == dict.fromkeys(sizes, 16)
    with pytest.raises(ValueError, match="arms"):
        v2.with_arms(0)


TINY_V2 = BenchmarkSpec("tiny-v2", arm_seeds=(0,), fit_excitation_seeds=(0,), fit_seconds=10.0, test_episodes=1,
                        test_seconds=20.0, env=dict(eval.bench.specs.BENCHMARKS["bench-v2"].env), headline="observable")


def test_cli_leaderboard_tier_all(tmp_path, capsys, monkeypatch):
    """`gmmcd leaderboard --tier all` on a tiny bench-v2 (two tiers): one leaderboard directory per tier, the tier map's
    tables, its markdown and heat map, and report.html; the map's figures are each tier's own leaderboard's, and the
    tiers' rollouts are their own."""
    # Catches --tier all running only the benchmark's own tier, every tier on the same rollouts (equal figures), or a
    # map whose figures are not the tiers' leaderboards'.
    monkeypatch.setitem(eval.bench.specs.BENCHMARKS, "tiny-v2", TINY_V2)
    monkeypatch.setattr(gmmcd_env.sim.tiers, "TIERS", {name: gmmcd_env.sim.tiers.TIERS[name] for name in ("paper", "hobby")})
    out, cache = tmp_path / "out", tmp_path / "cache"
    assert main(["leaderboard", "--benchmark", "tiny-v2", "--tier", "all", "--detector", "TR", "--detector", "GMM",
                 "--jobs", "1", "--no-progress", "--cache", str(cache), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    for name in ("tier_map.csv", "tier_pairs.csv", "tier_winners.csv", "tier_kendall.csv", "tier_map.md", "report.html"):
        assert (out / name).is_file(), name
    assert (out / "tier_map.png").read_bytes()[:8] == PNG_MAGIC
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == ["hobby", "paper"]
    table = pd.read_csv(out / "tier_map.csv")
    assert sorted(zip(table.tier, table.detector)) == [("hobby", "GMM"), ("hobby", "TR"), ("paper", "GMM"), ("paper", "TR")]
    for tier in ("paper", "hobby"):
        board = pd.read_csv(out / tier / "leaderboard.csv").set_index("detector")
        assert {"fp_at_tp90_all", "observable_share"} <= set(board.columns)  # the observable headline
        mine = table[table.tier == tier].set_index("detector")
        for detector in ("TR", "GMM"):
            assert mine.loc[detector, "fp_at_tp90"] == pytest.approx(board.loc[detector, "fp_at_tp90"], rel=1e-12)
        assert (out / tier / "report.html").is_file()
    assert not np.allclose(table[table.tier == "paper"].fp_at_tp90, table[table.tier == "hobby"].fp_at_tp90)
    assert len(list(cache.glob("*.parquet"))) == 4  # a fit and a test run per tier
    markdown = (out / "tier_map.md").read_text()
    assert "**paper**" in markdown and "**hobby**" in markdown and "Kendall" in markdown
    assert "**paper**" in printed and "tier_map.md" in printed
    page = (out / "report.html").read_text()
    assert "href='paper/report.html'" in page and "href='hobby/report.html'" in page
    assert "<th>Kendall tau</th>" in page and "p_value" not in page and "tier_a" not in page  # no raw column names


def test_cli_leaderboard_unknown_tier(tmp_path, capsys):
    """`gmmcd leaderboard --tier nosuch` is refused by argparse (exit 2) naming it and the tiers, writing nothing."""
    with pytest.raises(SystemExit) as exit_:
        main(["leaderboard", "--tier", "nosuch", "--out", str(tmp_path / "out"), "--cache", str(tmp_path / "c"),
              "--no-progress"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert "--tier" in err and "'nosuch'" in err and all(name in err for name in ("paper", "fine", "worn", "hobby"))
    assert list(tmp_path.iterdir()) == []
