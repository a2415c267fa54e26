"""detectors.residual: TR, Nom-f and ID-f against their definitions."""

import numpy as np
import pandas as pd
import pytest

import gmmcd_env  # noqa: F401  (registers the env id)
from detectors import (
    IdentifiedFriction,
    NominalFriction,
    TotalResidual,
)
from gmmcd_env.core.stribeck import NOMINAL_FRICTION, StribeckParams, stribeck_torque
from gmmcd_env.data.dataset import collect


def test_tr_normalises_per_joint():
    """TR's score is max_i |r_i| / std_i with std_i the (ddof=0) spread of joint i's residual in the fit data."""
    rng = np.random.default_rng(6)
    n = 3000
    train = pd.DataFrame({"qd1": rng.normal(size=n), "r1": rng.normal(0, 0.02, n),
                          "qd2": rng.normal(size=n), "r2": rng.normal(0, 0.2, n)})
    det = TotalResidual().fit(train)
    std = train[["r1", "r2"]].to_numpy().std(axis=0)
    np.testing.assert_allclose(det.scale_, std, rtol=1e-12)
    assert 8 < det.scale_[1] / det.scale_[0] < 12
    test = pd.DataFrame({"qd1": rng.normal(size=200), "r1": rng.normal(0, 0.05, 200),
                         "qd2": rng.normal(size=200), "r2": rng.normal(0, 0.3, 200)})
    test.loc[0, ["r1", "r2"]] = [5 * std[0], 0.0]  # 5 sigma on the quiet joint only
    expected = np.maximum(np.abs(test["r1"]) / std[0], np.abs(test["r2"]) / std[1]).to_numpy()
    scores = det.score_samples(test)
    np.testing.assert_allclose(scores, expected, rtol=1e-12)
    assert scores[0] == pytest.approx(5.0)


@pytest.fixture(scope="module")
def nominal_friction_data():
    """r = -stribeck_torque(qd) (nominal curve) + N(0, 0.005) on one joint, qd dense around 0."""
    rng = np.random.default_rng(7)
    n = 4000
    qd = np.concatenate([rng.normal(0, 0.05, n // 2), rng.uniform(-2, 2, n // 2)])
    return pd.DataFrame({"qd1": qd, "r1": -stribeck_torque(qd) + rng.normal(0, 0.005, n)})


def test_nom_f_compensates_the_nominal_curve(nominal_friction_data):
    """On r = -tau_f,nominal(qd) + noise, Nom-f's residual estimate is far smaller than TR's, and a small
    external torque stands out for Nom-f but not for TR."""
    data = nominal_friction_data
    nom, tr = NominalFriction().fit(data), TotalResidual().fit(data)
    assert nom.friction == NOMINAL_FRICTION
    assert nom.scale_[0] == pytest.approx(0.005, rel=0.1)
    assert nom.scale_[0] < 0.1 * tr.scale_[0]
    # the external-torque estimate in Nm (score x scale for one joint)
    assert np.mean(nom.score_samples(data) * nom.scale_[0]) < 0.1 * np.mean(tr.score_samples(data) * tr.scale_[0])
    pushed = data.assign(r1=data["r1"] + 0.05)  # 0.05 Nm external torque, 10 noise sigmas
    assert np.median(nom.score_samples(pushed)) > nom.threshold_
    assert np.median(tr.score_samples(pushed)) < tr.threshold_


def test_nom_f_expected_residual_is_minus_nominal_stribeck(nominal_friction_data):
    """Nom-f's expected residual is exactly -stribeck_torque(qd, NOMINAL_FRICTION): score = |r + tau_f| / std."""
    data = nominal_friction_data
    nom = NominalFriction().fit(data)
    qd = data[["qd1"]].to_numpy()
    np.testing.assert_array_equal(nom._expected(qd), -stribeck_torque(qd, NOMINAL_FRICTION))
    e = data["r1"].to_numpy() + stribeck_torque(data["qd1"].to_numpy(), NOMINAL_FRICTION)
    np.testing.assert_allclose(nom.scale_[0], e.std(), rtol=1e-12)
    np.testing.assert_allclose(nom.score_samples(data), np.abs(e) / e.std(), rtol=1e-12)


def test_nom_f_uses_its_friction_parameter(nominal_friction_data):
    """Nom-f with friction=P compensates -stribeck_torque(qd, P), not the nominal curve."""
    other = StribeckParams(static=0.3, coulomb=0.1, viscous=0.01, stribeck_velocity=0.05)
    data = nominal_friction_data
    nom = NominalFriction(friction=other).fit(data)
    e = data["r1"].to_numpy() + stribeck_torque(data["qd1"].to_numpy(), other)
    np.testing.assert_allclose(nom.score_samples(data), np.abs(e) / e.std(), rtol=1e-12)


def test_id_f_identifies_stribeck_parameters():
    """ID-f recovers static, Coulomb, viscous friction within 10 % and the Stribeck velocity within 2x."""
    truth = StribeckParams(static=0.4, coulomb=0.2, viscous=0.05, stribeck_velocity=0.05)
    rng = np.random.default_rng(8)
    n = 4000
    qd = np.concatenate([rng.normal(0, 0.1, n // 2), rng.uniform(-2, 2, n // 2)])
    data = pd.DataFrame({"qd1": qd, "r1": -stribeck_torque(qd, truth) + rng.normal(0, 0.01, n)})
    det = IdentifiedFriction().fit(data)
    (found,) = det.friction_
    assert isinstance(found, StribeckParams)
    assert found.static == pytest.approx(truth.static, rel=0.1)
    assert found.coulomb == pytest.approx(truth.coulomb, rel=0.1)
    assert found.viscous == pytest.approx(truth.viscous, rel=0.1)
    assert 0.5 * truth.stribeck_velocity <= found.stribeck_velocity <= 2 * truth.stribeck_velocity
    assert det.scale_[0] == pytest.approx(0.01, rel=0.2)


def test_id_f_is_the_same_on_any_blas_thread_count():
    """ID-f's least-squares fit is bit for bit the same whatever BLAS threads the caller runs on (on this 30 s
    excitation run it moved with them in the tenth digit), so a table does not depend on the machine's cores."""
    from threadpoolctl import threadpool_limits

    data = collect(episodes=1, seed=1, trajectory="excitation", pushes=False, episode_seconds=30.0)
    fits = []
    for threads in (1, 3):
        with threadpool_limits(threads, user_api="blas"):
            fits.append(IdentifiedFriction().fit(data))
    one, three = fits
    assert one.friction_ == three.friction_ and one.scale_.tobytes() == three.scale_.tobytes()
