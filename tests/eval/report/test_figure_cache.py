"""eval.report.figure_cache: a figure with the same data and drawing code is copied, not drawn again."""

from functools import partial
from pathlib import Path

import pytest

from eval import write_outputs
from eval.bench.rollouts import CacheWarning
from eval.report.figure_cache import draw_all, figure_key
from tests.eval.report.test_outputs import snapshot


def draw_text(text: str, path: Path) -> None:
    """A stand-in drawing: writes ``text`` to ``path`` and records the call beside it."""
    path.write_text(text)
    with (path.parent.parent / "calls.txt").open("a") as calls:
        calls.write(f"{text}\n")


def calls(tmp_path: Path) -> list[str]:
    file = tmp_path / "calls.txt"
    return file.read_text().split() if file.exists() else []


def tasks_into(directory: Path, *texts: str) -> list[partial]:
    directory.mkdir(parents=True, exist_ok=True)
    return [partial(draw_text, text, directory / f"{i}.png") for i, text in enumerate(texts)]


def test_a_rerun_copies_every_figure_and_draws_none(tmp_path):
    """The second run, into another directory, copies the same bytes without calling the drawing functions."""
    cache = tmp_path / "cache"
    first = draw_all(tasks_into(tmp_path / "a", "x", "y"), cache)
    second = draw_all(tasks_into(tmp_path / "b", "x", "y"), cache)
    assert calls(tmp_path) == ["x", "y"]
    assert [p.read_text() for p in second] == ["x", "y"] and [p.parent.name for p in first + second] == list("aabb")


def test_changed_data_is_drawn_again(tmp_path):
    """A figure whose data changed has another key: it is drawn, the unchanged one copied."""
    cache = tmp_path / "cache"
    draw_all(tasks_into(tmp_path / "a", "x", "y"), cache)
    out = draw_all(tasks_into(tmp_path / "b", "x", "z"), cache)
    assert calls(tmp_path) == ["x", "y", "z"] and out[1].read_text() == "z"


def test_the_key_holds_the_file_name_not_the_directory(tmp_path):
    a, b = tasks_into(tmp_path / "a", "x"), tasks_into(tmp_path / "b", "x")
    assert figure_key(a[0]) == figure_key(b[0])
    assert figure_key(a[0]) != figure_key(partial(draw_text, "x", tmp_path / "a" / "other.png"))


def test_without_a_cache_everything_is_drawn(tmp_path):
    draw_all(tasks_into(tmp_path / "a", "x"), None)
    draw_all(tasks_into(tmp_path / "b", "x"), None)
    assert calls(tmp_path) == ["x", "x"]


def test_a_damaged_cached_figure_is_warned_of_and_drawn_again(tmp_path):
    cache = tmp_path / "cache"
    draw_all(tasks_into(tmp_path / "a", "x"), cache)
    (stored,) = cache.iterdir()
    stored.write_bytes(b"not a checksummed pickle")
    with pytest.warns(CacheWarning, match="drawing 0.png again"):
        out = draw_all(tasks_into(tmp_path / "b", "x"), cache)
    assert calls(tmp_path) == ["x", "x"] and out[0].read_text() == "x"


def test_a_task_needs_one_output_path(tmp_path):
    with pytest.raises(ValueError, match="exactly one output path"):
        draw_all([partial(draw_text, "x", tmp_path / "a.png", tmp_path / "b.png")], tmp_path / "cache")


def test_a_leaderboard_written_from_the_cache_is_the_same(result, tmp_path):
    """write_outputs with the figure cache: the first run draws every figure into the empty cache, the second copies
    every one of them (it stores nothing new) and writes the first's files, byte for byte."""
    cache = tmp_path / "cache"
    write_outputs(result, tmp_path / "one", figures=cache)
    stored = sorted(cache.iterdir())
    write_outputs(result, tmp_path / "two", figures=cache)
    one, two = snapshot(tmp_path / "one"), snapshot(tmp_path / "two")
    assert sorted(cache.iterdir()) == stored and len(stored) == sum(p.suffix == ".png" for p in one)
    assert one == two
