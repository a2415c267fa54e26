"""GMM-bic and GMM-cv: their component rules, held-out folds and the shared mixture cache."""

import numpy as np
import pandas as pd
import pytest
from sklearn.base import clone
from sklearn.mixture import GaussianMixture

from detectors import GMMCV, REGISTRY, GMMBic, GMMDetector, bic_elbow
from detectors.gmm import best_held_out, fold_labels
from detectors.mixture_cache import MIXTURES, MixtureCache
from gmmcd_env.utils.files import read_checksummed_pickle

RULES = {"GMM": "elbow", "GMM-bic": "bic", "GMM-cv": "cv"}


def blobs(centres, n, sd, rng):
    """``n`` rows around each of ``centres`` (2-D) with spread ``sd``, shuffled."""
    x = np.concatenate([np.asarray(c) + rng.normal(0, sd, (n, 2)) for c in centres])
    return x[rng.permutation(len(x))]


def frame(*joints, episode=None):
    """Frame with columns qd{i}, r{i} from the i-th (n x 2) array, and ``episode`` if given."""
    columns = {}
    for i, x in enumerate(joints, start=1):
        columns[f"qd{i}"], columns[f"r{i}"] = x[:, 0], x[:, 1]
    if episode is not None:
        columns["episode"] = episode
    return pd.DataFrame(columns)


def sklearn_mixture(k, x):
    """The detector's mixture settings, fitted by scikit-learn directly."""
    return GaussianMixture(k, covariance_type="full", random_state=0).fit(x)


@pytest.fixture(scope="module")
def bend_and_plain():
    """Two joints: six blobs in two far-apart groups of three (BIC elbow at K=2, minimum at K=6, the largest
    candidate with max_components=6) and one plain Gaussian (both at K=1)."""
    rng = np.random.default_rng(1)
    groups = [(-5, 0), (-5, 0.8), (-4.2, 0.4), (5, 0), (5, 0.8), (4.2, 0.4)]
    return blobs(groups, 250, 0.15, rng), rng.normal(size=(1500, 2))


def test_bic_rule_picks_the_bic_minimum_and_gmm_the_elbow(bend_and_plain):
    """bic_ equals scikit-learn's GaussianMixture.bic on the same features; GMM-bic picks its argmin and GMM
    its elbow, per joint; the data make the two rules disagree on joint 1."""
    data = frame(*bend_and_plain)
    reference = [np.array([sklearn_mixture(k, x).bic(x) for k in range(1, 7)]) for x in bend_and_plain]
    bic_det, elbow_det = GMMBic(max_components=6).fit(data), GMMDetector(max_components=6).fit(data)
    for det in (bic_det, elbow_det):
        assert len(det.bic_) == 2
        for got, ref in zip(det.bic_, reference):
            np.testing.assert_allclose(got, ref, rtol=1e-9)
    assert bic_det.n_components_ == [int(np.argmin(b)) + 1 for b in reference]
    assert elbow_det.n_components_ == [bic_elbow(b) + 1 for b in reference]
    assert bic_det.n_components_[0] != elbow_det.n_components_[0]


@pytest.mark.parametrize("name", list(RULES))
def test_rules_find_three_separated_components(name):
    """On one joint of three well-separated 2-D Gaussians, spread over three episodes, every rule picks K=3."""
    rng = np.random.default_rng(9)
    x = blobs([(-1.5, -0.5), (0.0, 0.6), (1.5, -0.5)], 600, 0.1, rng)
    det = REGISTRY[name](max_components=6).fit(frame(x, episode=np.repeat([0, 1, 2], 600)))
    assert det.component_rule == RULES[name]
    assert det.n_components_ == [3]


@pytest.fixture(scope="module")
def shifted_episode():
    """One joint, episodes 0 and 1 interleaved in blocks (not one contiguous run each); episode 1 lies in
    another region, so a mixture fitted without its rows explains them badly."""
    rng = np.random.default_rng(3)
    episode = np.repeat([0, 1, 0, 1], [400, 150, 400, 150])
    x = rng.normal(0, 0.3, (len(episode), 2)) + np.where(episode[:, None] == 1, [1.5, 1.0], [0.0, 0.0])
    return x, episode


def test_cv_loglik_is_held_out_likelihood_per_episode(shifted_episode):
    """cv_loglik_ holds, per fold (one per episode) and K, the mean log-likelihood of that episode's rows
    under scikit-learn's mixture fitted on the other episode's rows only, and K maximises the mean."""
    x, episode = shifted_episode
    det = GMMCV(max_components=3).fit(frame(x, episode=episode))
    (loglik,) = det.cv_loglik_
    assert loglik.shape == (2, 3)
    for fold in (0, 1):
        held_out = episode == fold
        expected = [sklearn_mixture(k, x[~held_out]).score(x[held_out]) for k in (1, 2, 3)]
        np.testing.assert_allclose(loglik[fold], expected, rtol=1e-9)
    assert det.n_components_ == [best_held_out(loglik) + 1]


def test_cv_fits_on_thinned_training_rows(shifted_episode):
    """With cv_samples below a fold's training rows, each candidate is fitted on every m-th training row
    (m = ceil(rows / cv_samples)) and still scored on the whole held-out episode."""
    x, episode = shifted_episode
    (loglik,) = GMMCV(max_components=2, cv_samples=50).fit(frame(x, episode=episode)).cv_loglik_
    for fold in (0, 1):
        held_out = episode == fold
        training = x[~held_out]
        thinned = training[:: -(-len(training) // 50)]
        assert len(thinned) <= 50 < len(training)
        expected = [sklearn_mixture(k, thinned).score(x[held_out]) for k in (1, 2)]
        np.testing.assert_allclose(loglik[fold], expected, rtol=1e-9)


@pytest.mark.parametrize("loglik, expected", [
    ([[-1.0, -0.5, -0.6], [-1.0, -0.9, -0.6]], 2),   # best mean (K=3), not best single fold (K=2)
    ([[-1.0, -0.5, -0.5], [-1.0, -0.7, -0.7]], 1),   # a tie goes to fewer components
    ([[-2.0, -3.0]], 0),
])
def test_best_held_out_is_the_best_mean_over_folds(loglik, expected):
    """best_held_out picks the candidate with the largest mean over folds, the first of equals."""
    assert best_held_out(np.array(loglik)) == expected


def test_cv_never_fits_on_the_held_out_episode(shifted_episode):
    """The held-out episode scores far below what any mixture fitted with its rows gives it."""
    x, episode = shifted_episode
    (loglik,) = GMMCV(max_components=3).fit(frame(x, episode=episode)).cv_loglik_
    leaked = [sklearn_mixture(k, x).score(x[episode == 1]) for k in (1, 2, 3)]
    assert np.all(loglik[1] < np.array(leaked) - 2.0)


@pytest.mark.parametrize("episode", [None, 0], ids=["no-episode-column", "one-episode"])
def test_cv_without_episodes_uses_contiguous_time_blocks(episode, shifted_episode):
    """Without two episodes the folds are cv_folds contiguous blocks of rows (here 4 blocks of 275 rows)."""
    x, _ = shifted_episode
    data = frame(x, episode=None if episode is None else np.full(len(x), episode))
    (loglik,) = GMMCV(max_components=2, cv_folds=4).fit(data).cv_loglik_
    block = np.arange(len(x)) // (len(x) // 4)
    expected = [[sklearn_mixture(k, x[block != b]).score(x[block == b]) for k in (1, 2)] for b in range(4)]
    np.testing.assert_allclose(loglik, expected, rtol=1e-9)


@pytest.mark.parametrize("episodes, folds, expected", [
    ([7, 7, 3, 3, 5, 5], 3, [0, 0, 1, 1, 2, 2]),           # one episode per fold, in order of appearance
    ([0, 1, 2, 3, 4, 5], 3, [0, 0, 1, 1, 2, 2]),           # six episodes dealt into three runs of two
    ([0, 0, 1, 1, 0, 0], 3, [0, 0, 1, 1, 0, 0]),           # two episodes: two folds, rows need not be contiguous
    (None, 3, [0, 0, 1, 1, 2, 2]),                         # no episodes: contiguous blocks
    ([4, 4, 4, 4, 4, 4], 2, [0, 0, 0, 1, 1, 1]),           # a single episode: contiguous blocks
])
def test_fold_labels(episodes, folds, expected):
    """fold_labels splits by whole episodes when there are two or more, else into contiguous blocks."""
    labels = fold_labels(None if episodes is None else np.array(episodes), 6, folds)
    np.testing.assert_array_equal(labels, expected)


@pytest.mark.parametrize("params, match", [({"component_rule": "aic"}, "component_rule"),
                                           ({"component_rule": "cv", "cv_folds": 1}, "cv_folds"),
                                           ({"component_rule": "cv", "cv_samples": 5}, "cv_samples")])
def test_bad_rule_parameters(params, match):
    """An unknown component_rule, cv_folds < 2 or cv_samples < 10 makes fit raise ValueError naming it."""
    with pytest.raises(ValueError, match=match):
        GMMDetector(**params).fit(frame(np.random.default_rng(0).normal(size=(200, 2))))


@pytest.mark.parametrize("cls, rule", [(GMMBic, "bic"), (GMMCV, "cv")])
def test_registry_subclasses_only_change_the_default(cls, rule, bend_and_plain):
    """GMMBic / GMMCV are GMMDetector with another default component_rule: same parameters (also through
    clone), same fit; set back to "elbow" they fit the GMM and keep no cv_loglik_."""
    assert cls().get_params() == GMMDetector(component_rule=rule).get_params()
    assert clone(cls()).get_params() == cls().get_params()
    data = frame(*bend_and_plain)
    ours, plain = cls(max_components=4).fit(data), GMMDetector(max_components=4, component_rule=rule).fit(data)
    np.testing.assert_array_equal(ours.score_samples(data), plain.score_samples(data))
    assert ours.n_components_ == plain.n_components_
    elbow = ours.set_params(component_rule="elbow").fit(data)
    assert elbow.n_components_ == GMMDetector(max_components=4).fit(data).n_components_
    assert not hasattr(elbow, "cv_loglik_")


def fitted_results(data):
    """(threshold_, n_components_, bic_, cv_loglik_, scores) of GMM, GMM-bic and GMM-cv fitted on ``data``."""
    out = []
    for name in RULES:
        det = REGISTRY[name](max_components=4).fit(data)
        out.append((det.threshold_, det.n_components_, det.bic_, getattr(det, "cv_loglik_", None), det.score_samples(data)))
    return out


def test_cache_changes_no_result(bend_and_plain, monkeypatch):
    """Fits with the cache off, cold and warm are identical to the bit."""
    data = frame(*bend_and_plain, episode=np.repeat([0, 1, 2], 500))
    MIXTURES.clear()
    with monkeypatch.context() as m:
        m.setattr(MIXTURES, "maxsize", 0)
        off = fitted_results(data)
        assert len(MIXTURES) == 0 and MIXTURES.hits == 0
    cold, warm = fitted_results(data), fitted_results(data)
    assert MIXTURES.hits > 0
    for got in (cold, warm):
        for a, b in zip(got, off):
            assert a[0] == b[0] and a[1] == b[1]
            for x, y in zip(a[2:], b[2:]):
                np.testing.assert_array_equal(np.asarray(x), np.asarray(y))


def test_rules_share_the_candidate_fits(bend_and_plain):
    """After GMM, GMM-bic fits nothing new and GMM-cv only its fold fits (2 joints x 4 K, 3 folds)."""
    data = frame(*bend_and_plain, episode=np.repeat([0, 1, 2], 500))
    MIXTURES.clear()
    GMMDetector(max_components=4).fit(data)
    assert (MIXTURES.hits, MIXTURES.misses) == (0, 8)
    GMMBic(max_components=4).fit(data)
    assert (MIXTURES.hits, MIXTURES.misses) == (8, 8)
    GMMCV(max_components=4).fit(data)
    assert (MIXTURES.hits, MIXTURES.misses) == (16, 8 + 3 * 8)


def test_rules_share_the_candidates_bic(bend_and_plain, monkeypatch):
    """The BIC of each candidate is scored once, with its fit: GMM-bic and GMM-cv after GMM score none again, and
    their bic_ is scikit-learn's BIC of the same fit to the bit."""
    data = frame(*bend_and_plain, episode=np.repeat([0, 1, 2], 500))
    scored, bic = [], GaussianMixture.bic
    monkeypatch.setattr(GaussianMixture, "bic", lambda self, x: scored.append(1) or bic(self, x))
    MIXTURES.clear()
    first = GMMDetector(max_components=4).fit(data)
    assert len(scored) == 2 * 4
    later = [GMMBic(max_components=4).fit(data), GMMCV(max_components=4).fit(data)]
    assert len(scored) == 2 * 4
    for det in (first, *later):
        for j, x in enumerate(bend_and_plain):
            np.testing.assert_array_equal(det.bic_[j], [bic(sklearn_mixture(k, x), x) for k in range(1, 5)])


def test_cache_hands_out_copies():
    """Altering a mixture the cache returned (on a miss or a hit) leaves the cached fit as it was."""
    cache, x = MixtureCache(), np.random.default_rng(0).normal(size=(300, 2))
    first = cache.fit(GaussianMixture(2, random_state=0), x)
    means = first.means_.copy()
    handed_out = [first]
    for hits in (1, 2):
        handed_out[-1].means_ += 1.0
        handed_out.append(cache.fit(GaussianMixture(2, random_state=0), x))
        assert cache.hits == hits and handed_out[-1] is not handed_out[-2]
        np.testing.assert_array_equal(handed_out[-1].means_, means)


def test_cache_key_and_bound():
    """Other data, another K or another setting of the mixture is a miss; the least recently used fit goes
    first when the cache is full; a mixture without an int random_state is never cached."""
    cache, rng = MixtureCache(maxsize=2), np.random.default_rng(0)
    x, y = rng.normal(size=(300, 2)), rng.normal(size=(300, 2))
    for model, data in [(GaussianMixture(1, random_state=0), x), (GaussianMixture(1, random_state=0), y),
                        (GaussianMixture(2, random_state=0), x), (GaussianMixture(1, random_state=0, tol=1e-4), x)]:
        cache.fit(model, data)
    assert (cache.hits, cache.misses, len(cache)) == (0, 4, 2)
    cache.fit(GaussianMixture(2, random_state=0), x)  # still held (third of the four), now the most recent
    cache.fit(GaussianMixture(1, random_state=0), x)  # evicted first
    assert (cache.hits, cache.misses, len(cache)) == (1, 5, 2)
    cache.fit(GaussianMixture(1, random_state=None), x)
    assert (cache.hits, cache.misses, len(cache)) == (1, 5, 2)


def test_fits_on_disk_serve_a_fresh_process_without_fitting(tmp_path, monkeypatch):
    """Inside ``on_disk`` every fit is written to the directory; a cache with an empty memory (a fresh process) then
    reads each one back, fitting nothing, and the detector's results are the same to the bit."""
    x = np.random.default_rng(1).normal(size=(400, 2))
    first = MixtureCache()
    with first.on_disk(tmp_path):
        fitted = [first.fit(GaussianMixture(k, random_state=0), x) for k in (1, 2, 3)]
    assert first.directory is None and len(list(tmp_path.glob("*.pickle"))) == 3 and first.misses == 3

    def no_fitting(self, *args, **kwargs):
        raise AssertionError("fitted although the fit was on disk")

    fresh = MixtureCache()
    with fresh.on_disk(tmp_path), monkeypatch.context() as m:
        m.setattr(GaussianMixture, "fit", no_fitting)
        again = [fresh.fit(GaussianMixture(k, random_state=0), x) for k in (1, 2, 3)]
    assert (fresh.hits, fresh.misses) == (3, 0)
    for a, b in zip(fitted, again):
        np.testing.assert_array_equal(a.means_, b.means_)
        np.testing.assert_array_equal(a.covariances_, b.covariances_)
    with fresh.on_disk(tmp_path):  # other data: another key, fitted
        fresh.fit(GaussianMixture(1, random_state=0), x + 1.0)
    assert fresh.misses == 1 and len(list(tmp_path.glob("*.pickle"))) == 4


def test_a_damaged_fit_on_disk_is_warned_of_and_fitted_again(tmp_path):
    x = np.random.default_rng(2).normal(size=(300, 2))
    cache = MixtureCache()
    with cache.on_disk(tmp_path):
        cache.fit(GaussianMixture(2, random_state=0), x)
    (stored,) = tmp_path.glob("*.pickle")
    stored.write_bytes(b"damaged")
    fresh = MixtureCache()
    with fresh.on_disk(tmp_path), pytest.warns(RuntimeWarning, match="fitting again"):
        refit = fresh.fit(GaussianMixture(2, random_state=0), x)
    assert fresh.misses == 1 and refit.converged_
    assert isinstance(read_checksummed_pickle(stored), bytes)  # written again, whole

