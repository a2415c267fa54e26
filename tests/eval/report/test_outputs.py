"""eval.report.outputs.write_outputs: every file, written whole, replacing only gmmcd's own.

The tests of the directory's handling share one figure cache (``figures``), so that the figures are drawn once; a
plot monkeypatched to fail has another key, so it is drawn (and fails) all the same. Drawing itself is checked
without the cache (two workers against one) and in ``test_figure_cache.py``."""



import os
import pathlib
import re

import numpy as np
import pandas as pd
import pytest

import eval.bench.leaderboard
import eval.bench.specs
import eval.report.outputs
from eval import write_outputs
from tests.support.images import PNG_MAGIC


def snapshot(directory):
    return {p.relative_to(directory): p.read_bytes() for p in sorted(directory.rglob("*")) if p.is_file()}


def test_write_outputs(result, tmp_path, figures):
    """CSVs, Markdown, one ROC PNG per detector plus the overlay, the CD diagram, the paper's figures and a
    self-contained HTML report; a one-arm run says it is too small to rank."""
    out = tmp_path / "out"
    write_outputs(result, out, figures=figures)
    table = result.table()
    csv = pd.read_csv(out / "leaderboard.csv")
    assert list(csv.detector) == list(table.detector)
    np.testing.assert_allclose(csv.fp_at_tp90, table.fp_at_tp90)
    assert {"fp_at_tp90_ci_low", "fp_at_tp90_ci_high", "rank", "group"} <= set(csv.columns)
    pairs = pd.read_csv(out / "pairwise.csv")
    assert list(pairs.columns) == ["detector_a", "detector_b", "metric", "mean_diff", "ci_low", "ci_high", "p_value",
                                   "p_holm"]
    md = (out / "leaderboard.md").read_text()
    note, *lines = [line for line in md.splitlines() if line.strip()]
    assert note.startswith("Too small to rank: 1 arm")
    assert all(line.startswith("|") for line in lines) and re.match(r"^\|[ :|-]+\|$", lines[1])
    for name in table.detector:
        assert name in md
    pngs = ["roc_all.png", "roc_tr.png", "roc_gmm.png", "cd_diagram.png", "fig4_mixtures.png", "fig5_window.png",
            "fig6_roc_band.png"]
    for png in pngs:
        assert (out / png).read_bytes()[:8] == PNG_MAGIC, png
    report = (out / "report.html").read_text()
    assert "http://" not in report and "https://" not in report and 'src="file' not in report
    images = re.findall(r"<img[^>]*>", report)
    assert len(images) == len(pngs)
    assert all('src="data:image/png;base64,' in img for img in images)
    assert "Too small to rank" in report
    for name in table.detector:
        assert f"<td>{name}</td>" in report


def test_write_outputs_replaces_only_its_own_files(result, tmp_path, figures):
    """Writing again replaces the earlier output's files (one it no longer writes disappears) and keeps a
    file the user put there; the directory has the permissions the umask gives, not mkdtemp's 0700."""
    out = tmp_path / "out"
    write_outputs(result, out, figures=figures)
    assert (out / "roc_gmm.png").exists()
    assert out.stat().st_mode & 0o777 == 0o777 & ~current_umask()
    (out / "notes.txt").write_text("mine")
    only_tr = eval.bench.leaderboard.LeaderboardResult(result.name, result.description,
                                                 {k: v for k, v in result.evaluations.items() if k[0] == "TR"},
                                                 result.arms, result.paths)
    write_outputs(only_tr, out, figures=figures)
    assert (out / "notes.txt").read_text() == "mine"
    assert not (out / "roc_gmm.png").exists() and (out / "roc_tr.png").exists()
    assert list(pd.read_csv(out / "leaderboard.csv").detector) == ["TR"]
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def current_umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_write_outputs_refuses_a_directory_it_did_not_write(result, tmp_path, figures):
    """A non-empty directory gmmcd did not write is refused, its files untouched; with force the outputs
    go in beside them. A file of the user's with an output's name is never overwritten."""
    out = tmp_path / "thesis"
    out.mkdir()
    (out / "thesis.tex").write_text("chapter 1")
    with pytest.raises(FileExistsError, match="not an output of gmmcd.*thesis.tex.*--force"):
        write_outputs(result, out, figures=figures)
    assert snapshot(out) == {pathlib.Path("thesis.tex"): b"chapter 1"}
    write_outputs(result, out, force=True, figures=figures)
    assert (out / "thesis.tex").read_text() == "chapter 1" and (out / "leaderboard.csv").exists()
    (out / "leaderboard.md").write_text("my edits")
    with pytest.raises(FileExistsError, match="leaderboard.md was not written by gmmcd"):
        write_outputs(result, out, figures=figures)
    assert (out / "leaderboard.md").read_text() == "my edits" and (out / "thesis.tex").exists()


def test_write_outputs_refuses_a_file(result, tmp_path, figures):
    """An existing file as the output directory is refused, left as it was, with nothing beside it."""
    out = tmp_path / "report"
    out.write_text("keep me")
    with pytest.raises(NotADirectoryError, match="not a directory"):
        write_outputs(result, out, figures=figures)
    assert out.read_text() == "keep me" and [p.name for p in tmp_path.iterdir()] == ["report"]


def _fail(*args, **kwargs):
    raise RuntimeError("plotting failed")


def test_failed_write_leaves_nothing(result, tmp_path, monkeypatch, figures):
    """A write failing midway leaves no `out` (none was there) and no temporary directory."""
    out = tmp_path / "out"
    monkeypatch.setattr(eval.report.outputs, "plot_all", _fail)
    with pytest.raises(RuntimeError, match="plotting failed"):
        write_outputs(result, out, figures=figures)
    assert list(tmp_path.iterdir()) == []


def test_failed_write_keeps_the_earlier_output(result, tmp_path, monkeypatch, figures):
    """A write failing midway leaves an earlier run's `out` untouched, with nothing beside it."""
    out = tmp_path / "out"
    write_outputs(result, out, figures=figures)
    (out / "mine.txt").write_text("kept")
    before = snapshot(out)
    monkeypatch.setattr(eval.report.outputs, "plot_all", _fail)
    with pytest.raises(RuntimeError, match="plotting failed"):
        write_outputs(result, out, figures=figures)
    assert snapshot(out) == before
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_failed_swap_keeps_the_earlier_output(result, tmp_path, monkeypatch, figures):
    """If moving the new output into place fails, the earlier run's `out` is still there, untouched."""
    out = tmp_path / "out"
    write_outputs(result, out, figures=figures)
    before = snapshot(out)
    rename = pathlib.Path.rename

    def failing_rename(self, target):
        if self.name.startswith(".out-") and not self.name.endswith("-old"):  # the new output's temporary dir
            raise OSError("rename failed")
        return rename(self, target)

    monkeypatch.setattr(pathlib.Path, "rename", failing_rename)
    with pytest.raises(OSError, match="rename failed"):
        write_outputs(result, out, figures=figures)
    monkeypatch.undo()
    assert out.is_dir() and snapshot(out) == before
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_figures_drawn_on_two_workers_are_the_same(result, tmp_path):
    """Drawing the figures on a pool writes the same bytes as drawing them in this process."""
    write_outputs(result, tmp_path / "one", jobs=1)
    write_outputs(result, tmp_path / "two", jobs=2)
    one, two = snapshot(tmp_path / "one"), snapshot(tmp_path / "two")
    assert one.keys() == two.keys() and any(p.suffix == ".png" for p in one)
    assert [p for p in one if one[p] != two[p]] == []
