"""`gmmcd leaderboard` and `gmmcd figures --paper` on a tiny benchmark."""

import re
import textwrap

import pandas as pd
import pytest

import eval.bench.leaderboard
import eval.bench.specs
import eval.report.outputs
from eval.cli.main import main
from tests.eval.tiny import TINY
from tests.support.images import PNG_MAGIC


def test_cli_leaderboard_unknown_benchmark(tmp_path, capsys):
    """`gmmcd leaderboard --benchmark nope` exits 2 naming the benchmark and the choices, writing nothing."""
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exit_:
        main(["leaderboard", "--benchmark", "nope", "--out", str(out), "--cache", str(tmp_path / "c"), "--no-progress"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert "'nope'" in err and "bench-v0" in err
    assert list(tmp_path.iterdir()) == []


def _cli_leaderboard(out, cache, *detectors):
    args = ["leaderboard", "--benchmark", "tiny", "--out", str(out), "--cache", str(cache), "--no-progress",
            "--jobs", "1"]
    for d in detectors:
        args += ["--detector", d]
    return main(args)


def test_cli_leaderboard(result, cache, tmp_path, capsys, monkeypatch):
    """`gmmcd leaderboard --benchmark tiny --detector TR` writes the outputs for that detector."""
    monkeypatch.setitem(eval.bench.specs.BENCHMARKS, "tiny", TINY)
    out = tmp_path / "out"
    assert _cli_leaderboard(out, cache, "TR") == 0
    printed = capsys.readouterr().out
    assert "TR" in printed
    phases = re.search(r"\(rollouts ([0-9.]+) s, evaluations ([0-9.]+) s, outputs ([0-9.]+) s\)$", printed.strip())
    total = re.search(r"ROC plots in ([0-9]+) s", printed)
    assert phases and total, printed[-300:]  # the run's phases, each timed, within its whole time
    assert sum(float(x) for x in phases.groups()) <= float(total.group(1)) + 1.0
    for name in ("leaderboard.csv", "leaderboard.md", "report.html", "roc_all.png", "roc_tr.png"):
        assert (out / name).exists(), name
    csv = pd.read_csv(out / "leaderboard.csv")
    assert list(csv.detector) == ["TR"]
    expected = result.table().set_index("detector").loc["TR"]
    assert csv.fp_at_tp90.iloc[0] == pytest.approx(expected.fp_at_tp90)


USER_DETECTOR = '''
import numpy as np

from detectors import Detector


class LargestVelocityResidual(Detector):
    """A user's detector: the largest |r_i * (1 + |qd_i|)| over joints, scaled on the fitting data."""

    track = "unsupervised"

    def _fit(self, x):
        self.scale_ = np.abs(x["r"] * (1 + np.abs(x["qd"]))).std(axis=0)

    def _score(self, x):
        return (np.abs(x["r"] * (1 + np.abs(x["qd"]))) / self.scale_).max(axis=1)
'''


def test_cli_user_detector(result, cache, tmp_path, capsys, monkeypatch):
    """A detector given by dotted path appears on the leaderboard with its own track."""
    (tmp_path / "my_gmmcd_plugin.py").write_text(textwrap.dedent(USER_DETECTOR))
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setitem(eval.bench.specs.BENCHMARKS, "tiny", TINY)
    out = tmp_path / "out"
    assert _cli_leaderboard(out, cache, "TR", "my_gmmcd_plugin:LargestVelocityResidual") == 0
    csv = pd.read_csv(out / "leaderboard.csv").set_index("detector")
    assert sorted(csv.index) == ["LargestVelocityResidual", "TR"]
    assert csv.loc["LargestVelocityResidual", "track"] == "unsupervised"
    assert csv.loc["TR", "track"] == "paper"
    assert 0.0 <= csv.loc["LargestVelocityResidual", "fp_at_tp90"] <= 1.0
    assert (out / "roc_largestvelocityresidual.png").read_bytes()[:8] == PNG_MAGIC


def test_cli_paper_figures(result, cache, tmp_path, monkeypatch, capsys):
    """`gmmcd figures --paper --benchmark tiny` writes Figs. 4-6 of that run (from the cached rollouts)."""
    monkeypatch.setitem(eval.bench.specs.BENCHMARKS, "tiny", TINY)
    out = tmp_path / "figs"
    assert main(["figures", "--paper", "--benchmark", "tiny", "--cache", str(cache), "--out", str(out),
                 "--detector", "TR", "--detector", "GMM", "--no-progress"]) == 0
    names = sorted(p.name for p in out.glob("*.png"))
    assert names == ["fig4_mixtures.png", "fig5_window.png", "fig6_roc_band.png"]
    for name in names:
        assert (out / name).read_bytes()[:8] == PNG_MAGIC
    assert capsys.readouterr().out.count("wrote") == 3
    with pytest.raises(SystemExit, match="2"):
        main(["figures", "--paper", "--benchmark", "nope", "--out", str(out)])


@pytest.mark.parametrize("command", ["leaderboard", "evaluate"])
def test_cli_out_keeps_what_is_there(log, cache, tmp_path, capsys, monkeypatch, command):
    """`--out d` on a directory holding the user's thesis.tex, or on an existing file, exits 2 with one line
    before any work, leaving them as they were; `--force` writes beside thesis.tex, keeping it."""
    monkeypatch.setitem(eval.bench.specs.BENCHMARKS, "tiny", TINY)
    args = {"leaderboard": ["leaderboard", "--benchmark", "tiny", "--cache", str(cache), "--jobs", "1"],
            "evaluate": ["evaluate", "--data", str(log), "--fit", "episode == 0"]}[command]
    args += ["--detector", "TR", "--no-progress", "--out"]
    real = {name: getattr(module, name) for module, name in [(eval.bench.leaderboard, "run_leaderboard"),
                                                              (eval.bench.leaderboard, "evaluate")]}

    def no_work(*a, **k):
        raise AssertionError("worked before checking --out")

    monkeypatch.setattr(eval.bench.leaderboard, "run_leaderboard", no_work)
    monkeypatch.setattr(eval.bench.leaderboard, "evaluate", no_work)
    thesis = tmp_path / "d"
    thesis.mkdir()
    (thesis / "thesis.tex").write_text("chapter 1")
    (tmp_path / "f").write_text("a file")
    assert main([*args, str(thesis)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not an output of gmmcd" in err and "--force" in err
    assert main([*args, str(tmp_path / "f")]) == 2
    assert "not a directory" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d", "f"] and (tmp_path / "f").read_text() == "a file"
    assert [p.name for p in thesis.iterdir()] == ["thesis.tex"]
    for name, function in real.items():
        monkeypatch.setattr(eval.bench.leaderboard, name, function)
    assert main([*args, str(thesis), "--force"]) == 0
    assert (thesis / "thesis.tex").read_text() == "chapter 1" and (thesis / "leaderboard.csv").exists()


@pytest.mark.xdist_group("supervised track")  # with the leaderboard's test of the row: one fit of GB-sup
def test_cli_leaderboard_supervised(labelled_cache, tmp_path, capsys, monkeypatch):
    """`--supervised` adds the supervised track's row where the benchmark has labelled runs, and is refused with
    one line where it has none; without it the default detectors are the collision-free registry's."""
    from detectors import REGISTRY, SUPERVISED_REGISTRY
    from eval.cli.common import chosen_detectors
    from tests.eval.tiny import TINY_LABELLED

    assert [name for name, _ in chosen_detectors(None)] == list(REGISTRY)
    assert [name for name, _ in chosen_detectors(None, supervised=True)] == [*REGISTRY, *SUPERVISED_REGISTRY]
    monkeypatch.setitem(eval.bench.specs.BENCHMARKS, "tiny", TINY)
    args = ["leaderboard", "--benchmark", "tiny", "--out", str(tmp_path / "out"), "--cache", str(labelled_cache),
            "--no-progress", "--jobs", "1", "--supervised"]
    assert main(args) == 2
    assert "no labelled runs" in capsys.readouterr().err
    monkeypatch.setitem(eval.bench.specs.BENCHMARKS, "tiny", TINY_LABELLED)
    assert main([*args, "--detector", "TR", "--detector", "GB-sup"]) == 0
    table = pd.read_csv(tmp_path / "out" / "leaderboard.csv")
    assert dict(zip(table.detector, table.track)) == {"TR": "paper", "GB-sup": "supervised"}
