"""The tiny benchmark the eval tests run: one arm, a 10 s fit and a 20 s test run."""

from dataclasses import replace

from eval import BenchmarkSpec

TINY = BenchmarkSpec("tiny", arm_seeds=(0,), fit_excitation_seeds=(0,), fit_seconds=10.0, test_episodes=1,
                     test_seconds=20.0)
# The same with one labelled pushed run for the supervised track, on the observable headline (bench-v2's)
TINY_LABELLED = replace(TINY, name="tiny-labelled", labelled_episodes=1, headline="observable")
