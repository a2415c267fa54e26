"""detectors.free_decay: the fast filter restarts on the observer's free decay, and only there."""

import numpy as np
import pandas as pd
import pytest

from detectors import REGISTRY, FastRelease, FreeDecayLowPassedGMM, FreeDecayRelease, LowPassedGMM
from detectors.base import sample_steps, shared_fits_key
from detectors.free_decay import OBSERVER_GAIN
from detectors.smoothed import low_pass
from gmmcd_env.control.observer import DEFAULT_GAIN
from gmmcd_env.core.constants import CONTROL_DT as DT
from tests.detectors.support import synthetic

FIT = synthetic(n_joints=2, n=5000, seed=3)
START, DURATION = 1.0, 1.0  # s: the contact


def observed_contact(torque: float, noise: float = 0.0, rate: float = 1 / DT, seed: int = 0,
                     after: float = 0.0) -> pd.DataFrame:
    """Two joints at rest; on joint 1 a contact torque of ``torque`` Nm from 1 to 2 s, then ``after`` Nm, seen
    through the observer's law (r_k = a r_{k-1} + (1 - a) tau_k, a = exp(-K_O dt): after the release the residual
    decays freely), plus white noise of ``noise`` Nm on both residuals."""
    dt = 1.0 / rate
    t = np.arange(int(3.0 * rate)) * dt
    tau = np.where((t >= START) & (t < START + DURATION), torque, np.where(t >= START + DURATION, after, 0.0))
    a = np.exp(-DEFAULT_GAIN * dt)
    r = np.zeros_like(t)
    for k in range(1, len(t)):
        r[k] = a * r[k - 1] + (1.0 - a) * tau[k]
    rng = np.random.default_rng(seed)
    return pd.DataFrame({"t": t, "qd1": 0.0, "r1": r + rng.normal(0.0, noise, len(t)), "qd2": 0.0,
                         "r2": rng.normal(0.0, noise, len(t))})


def filtered(part: FreeDecayLowPassedGMM, data: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """Joint 1's residual through the part's filter, and through the plain low-pass of the same time constant."""
    plain = low_pass(data[["r1"]].to_numpy(), sample_steps(data, "test", "filter"), part.time_constant)[:, 0]
    return part._smooth(data, part.joints_)["r1"].to_numpy(), plain


@pytest.fixture(scope="module")
def part():
    return FreeDecayLowPassedGMM().fit(FIT)


def test_the_default_gain_is_the_envs_observer_gain():
    """The free decay tested is the env's observer's: K_O as gmmcd_env.control.observer has it."""
    assert OBSERVER_GAIN == DEFAULT_GAIN


def test_a_free_decay_is_followed_from_the_first_full_window(part):
    """Without noise the decay is exact from the last held sample on. From the first 10 ms window inside it (5 decay
    samples after the held one) the filter restarts at or below the residual (a longer window that still holds held
    samples fits the decay low), while the plain 15 ms low-pass holds it up by its closed form; once every window lies
    inside the decay (40 ms), the filter is the residual itself."""
    data = observed_contact(1.0)
    restarted, plain = filtered(part, data)
    t, r = data["t"].to_numpy(), data["r1"].to_numpy()
    since = t - (START + DURATION)  # the release: the torque is 0 from this sample on
    restarting = (since > 0.01 - 1e-9) & (since < 0.056)
    assert (restarted[restarting] <= r[restarting] + 1e-12).all()
    # the plain low-pass of a free decay from r0: r0 (T e^(-t/T) - tau e^(-t/tau)) / (T - tau), T = 1/K_O
    assert (plain[restarting] > 1.4 * r[restarting]).all()
    inside = (since > 0.04 - 1e-9) & (since < 0.056)
    np.testing.assert_allclose(restarted[inside], r[inside], rtol=1e-9, atol=0)
    assert restarted[since > 0.0].max() < 1.0 and (restarted[since > 0.056] < plain[since > 0.056]).all()


def test_the_level_target_restarts_at_the_disturbance_after_a_step():
    """With ``target="level"`` the test is against the observer's response to a step of the disturbance,
    b + c exp(-K_O t): after the torque steps from 3 to 0.3 Nm, once every window lies inside the response (40 ms) the
    filter is the torque now, 0.3 Nm, while the residual is still more than 0.1 Nm above it; the present-value
    restart, whose decay runs to zero, misses that level."""
    data = observed_contact(3.0, after=0.3)
    stepped = FreeDecayLowPassedGMM(target="level").fit(FIT)
    level, _ = filtered(stepped, data)
    present, _ = filtered(FreeDecayLowPassedGMM().fit(FIT), data)
    since = data["t"].to_numpy() - (START + DURATION)
    r = data["r1"].to_numpy()
    inside = (since > 0.04 - 1e-9) & (since < 0.06)
    np.testing.assert_allclose(level[inside], 0.3, rtol=1e-9)
    assert (r[inside] > 0.3 + 0.1).all() and np.abs(present[inside] - 0.3).max() > 0.05


def test_the_zero_target_ends_the_disturbance_at_the_first_full_window():
    """With ``target="zero"`` the test is the free decay's, and a pass restarts the filter at zero, the disturbance the
    decay implies: without noise, from the first 10 ms window inside the decay the filter is 0 while the residual is
    still above 0.45 Nm of its 1 Nm, and the present-value restart is still at the residual; before that window the two
    are the plain low-pass."""
    data = observed_contact(1.0)
    zeroed, plain = filtered(FreeDecayLowPassedGMM(target="zero").fit(FIT), data)
    present, _ = filtered(FreeDecayLowPassedGMM().fit(FIT), data)
    since = data["t"].to_numpy() - (START + DURATION)
    r = data["r1"].to_numpy()
    inside = (since > 0.01 - 1e-9) & (since < 0.014)
    assert (zeroed[inside] == 0.0).all() and (r[inside] > 0.45).all() and (present[inside] > 0.45).all()
    before = since < 0.01 - 1e-9
    np.testing.assert_allclose(zeroed[before], plain[before], rtol=0, atol=1e-12)


@pytest.mark.parametrize("target", ["present", "zero"])
def test_a_held_contact_is_not_restarted(target):
    """A contact that holds fits the constant, not the decay: over the hold the filter is the plain low-pass, also
    with noise (0.05 Nm against a 1 Nm contact), wherever the filter restarts."""
    part = FreeDecayLowPassedGMM(target=target).fit(FIT)
    for noise in (0.0, 0.05):
        data = observed_contact(1.0, noise=noise)
        restarted, plain = filtered(part, data)
        t = data["t"].to_numpy()
        hold = (t >= START + 0.1) & (t < START + DURATION)
        np.testing.assert_allclose(restarted[hold], plain[hold], rtol=0, atol=1e-12)


def test_the_row_ends_its_alarm_sooner_than_gmm_lp_release():
    """After a release through the observer, with noise, GMM-lp-decay's alarm ends at least 10 ms before
    GMM-lp-release's, and both cover the contact."""
    data = observed_contact(1.0, noise=0.05)
    rows = {name: REGISTRY[name]().fit(FIT) for name in ("GMM-lp-release", "GMM-lp-decay")}
    t = data["t"].to_numpy()
    ends = {name: t[det.predict(data)].max() for name, det in rows.items()}
    assert ends["GMM-lp-decay"] < ends["GMM-lp-release"] - 0.01
    during = (t >= START + 0.1) & (t < START + DURATION)
    assert all(det.predict(data)[during].mean() > 0.95 for det in rows.values())


@pytest.mark.parametrize("rate", [1 / DT, 10_000.0])
def test_online_equals_offline(rate):
    """The row's compiled update and the part's own update give the offline scores, at 500 Hz and at 10 kHz (where
    the longest window holds 400 samples and the online memory grows to hold them)."""
    data = pd.concat([observed_contact(1.0, 0.05, rate, seed=1), observed_contact(-0.7, 0.05, rate, seed=2)],
                     ignore_index=True)
    data["t"] = np.arange(len(data)) / rate
    data["qd1"] = np.sin(data["t"])
    data["episode"] = np.repeat([0, 1], len(data) // 2)
    data = data[(data["t"] % 3.0 > 0.8) & (data["t"] % 3.0 < 2.3)]  # around each release
    data = data.assign(t=data["t"] - data.groupby("episode")["t"].transform("min"))
    for det in (FreeDecayRelease().fit(FIT), FreeDecayLowPassedGMM().fit(FIT)):
        online = []
        for episode in (0, 1):
            det.reset()
            rows = data[data["episode"] == episode]
            online += [det.update(None, {"t": row.t, "qd": np.array([row.qd1, row.qd2]),
                                         "residual": np.array([row.r1, row.r2])}) for row in rows.itertuples()]
        np.testing.assert_allclose(online, det.score_samples(data), rtol=1e-12, atol=1e-12)


def test_a_nan_sample_makes_the_update_nan_until_reset():
    """As GMM-lp-release's: a NaN residual gives NaN from then on, and reset starts afresh."""
    det = FreeDecayRelease().fit(FIT)
    info = {"qd": np.zeros(2), "residual": np.zeros(2)}
    det.reset()
    assert np.isfinite(det.update(None, {**info, "t": 0.0}))
    assert np.isnan(det.update(None, {**info, "t": DT, "residual": np.array([np.nan, 0.0])}))
    assert all(np.isnan(det.update(None, {**info, "t": k * DT, "residual": np.array([5.0, 0.0])})) for k in range(2, 30))
    det.reset()
    assert np.isfinite(det.update(None, {**info, "t": 0.0}))


@pytest.mark.parametrize(("parameters", "match"), [
    ({"windows": ()}, "windows"), ({"windows": (0.01, -0.02)}, "windows"), ({"observer_gain": 0.0}, "observer_gain"),
    ({"level": float("nan")}, "level"), ({"target": "nowhere"}, "target")])
def test_bad_parameters_are_refused(parameters, match):
    with pytest.raises(ValueError, match=match):
        FreeDecayLowPassedGMM(**parameters).fit(FIT)


def test_a_residual_without_noise_is_refused():
    """The test's likelihood needs the residual's noise on the fitting data."""
    with pytest.raises(ValueError, match="does not vary"):
        FreeDecayLowPassedGMM().fit(FIT.assign(r2=0.0))


def test_registered_row():
    """GMM-lp-decay is GMM-lp-release with the restart on its fast part, evaluated beside GMM-lp."""
    row = REGISTRY["GMM-lp-decay"]()
    assert isinstance(row, FastRelease) and row.track == "unsupervised"
    assert isinstance(row._fast_detector(), FreeDecayLowPassedGMM)
    assert row._fast_detector().time_constant == FastRelease()._fast_detector().time_constant
    assert shared_fits_key(row) == shared_fits_key(LowPassedGMM())


def test_the_mixtures_are_the_plain_fast_parts(part):
    """Collision-free runs hold no release to end, so the mixtures are fitted on the plain low-pass: they are the
    plain 15 ms GMM-lp's (GMM-lp-release's fast part's), which the mixture cache then shares; the threshold is the
    quantile of the restarted scores."""
    plain = LowPassedGMM(time_constant=part.time_constant).fit(FIT)
    for ours, theirs in zip(part.detector_.mixtures_, plain.detector_.mixtures_):
        np.testing.assert_array_equal(ours.means_, theirs.means_)
        np.testing.assert_array_equal(ours.covariances_, theirs.covariances_)
    assert part.threshold_ == np.quantile(part.score_samples(FIT), 0.99)
