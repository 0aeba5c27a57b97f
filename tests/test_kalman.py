"""AKKF filter: reference equality with Ultralytics' KalmanFilterXYWH, hand-computed terms, covariance invariants."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from ultralytics.trackers.utils.kalman_filter import KalmanFilterXYWH

from akkf_plugin import AKKFKalmanFilter, ConfigError

OFF = dict(aamd=False, pavb=False, dmne=False, size_noise=0.05)  # the constant-velocity BoT-SORT filter


def random_states(rng, n):
    """Random plausible (mean, covariance) pairs: boxes 2..60 px, velocities of a few px/frame, SPD covariance."""
    mean = np.c_[rng.uniform(0, 640, n), rng.uniform(0, 512, n), rng.uniform(2, 60, (n, 2)), rng.normal(0, 3, (n, 4))]
    a = rng.normal(size=(n, 8, 8))
    cov = a @ a.transpose(0, 2, 1) + 0.5 * np.eye(8)
    return mean, cov


@pytest.mark.parametrize("seed", range(5))
def test_components_off_equals_ultralytics_filter(seed):
    rng = np.random.default_rng(seed)
    ours, ref = AKKFKalmanFilter(**OFF), KalmanFilterXYWH()
    mean, cov = random_states(rng, 40)
    z = mean[:, :4] + rng.normal(0, 1, (40, 4))
    np.testing.assert_allclose(ours.multi_predict(mean, cov)[0], ref.multi_predict(mean, cov)[0], atol=1e-9)
    np.testing.assert_allclose(ours.multi_predict(mean, cov)[1], ref.multi_predict(mean, cov)[1], atol=1e-9)
    for i in range(40):
        for a, b in zip(ours.initiate(z[i]), ref.initiate(z[i]), strict=True):
            np.testing.assert_allclose(a, b, atol=1e-9)
        for a, b in zip(ours.predict(mean[i], cov[i]), ref.predict(mean[i], cov[i]), strict=True):
            np.testing.assert_allclose(a, b, atol=1e-9)
        for a, b in zip(ours.project(mean[i], cov[i], 0.7), ref.project(mean[i], cov[i], 0.7), strict=True):
            np.testing.assert_allclose(a, b, atol=1e-9)
        for a, b in zip(ours.update(mean[i], cov[i], z[i]), ref.update(mean[i], cov[i], z[i]), strict=True):
            np.testing.assert_allclose(a, b, atol=1e-9)
        np.testing.assert_allclose(
            ours.gating_distance(mean[i], cov[i], z), ref.gating_distance(mean[i], cov[i], z), rtol=1e-9
        )


def test_long_sequence_matches_reference():
    """Predict/update cycles, with misses, stay identical to the reference over many steps."""
    rng = np.random.default_rng(7)
    ours, ref = AKKFKalmanFilter(**OFF), KalmanFilterXYWH()
    m1, c1 = ours.initiate(np.array([100.0, 80.0, 10.0, 9.0]))
    m2, c2 = ref.initiate(np.array([100.0, 80.0, 10.0, 9.0]))
    for k in range(300):
        m1, c1 = ours.predict(m1, c1)
        m2, c2 = ref.predict(m2, c2)
        if k % 7:
            z = np.array([100 + 3 * k, 80 - k, 10, 9]) + rng.normal(0, 0.5, 4)
            m1, c1 = ours.update(m1, c1, z)
            m2, c2 = ref.update(m2, c2, z)
    np.testing.assert_allclose(m1, m2, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(c1, c2, rtol=1e-9, atol=1e-9)


def test_aamd_hand_computed():
    kf = AKKFKalmanFilter(aamd=True, aamd_mode="always", pavb=False, dmne=False, alpha=0.2, beta=100.0)
    mean = np.array([[50.0, 50.0, 10.0, 10.0, 4.0, -2.0, 1.0, 1.0], [0, 0, 0.5, 0.5, 1, 1, 0, 0]])
    r = kf.retention(mean)
    # A = 100 -> D = 0.2 * 100 / 200 = 0.1 -> retention 0.9; tiny box: A = max(1, 0.25) = 1 -> D = 0.2/101
    np.testing.assert_allclose(r[0], [0.9, 0.9, 1.0, 1.0])
    np.testing.assert_allclose(r[1, :2], 1 - 0.2 / 101)
    new_mean, _ = kf.multi_predict(mean[:1], np.eye(8)[None])
    # position uses the previous velocity (x + vx), velocity is damped
    np.testing.assert_allclose(new_mean[0], [54, 48, 11, 11, 3.6, -1.8, 1, 1])


def test_pavb_hand_computed_and_both_signs_braked():
    kf = AKKFKalmanFilter(aamd=False, pavb=True, dmne=False, gamma=0.5, eps=2.0)
    mean = np.array([[0, 0, 10.0, 4.0, 0, 0, -1.0, 2.0], [0, 0, 1.0, 0.2, 0, 0, 1.0, -1.0]])
    r = kf.retention(mean)
    # D_w = 0.5/10 = 0.05, D_h = 0.5/4 = 0.125; second: max(w, eps) = 2 -> D = 0.25 for both
    np.testing.assert_allclose(r[0], [1, 1, 0.95, 0.875])
    np.testing.assert_allclose(r[1], [1, 1, 0.75, 0.75])
    new_mean, _ = kf.multi_predict(mean, np.tile(np.eye(8), (2, 1, 1)))
    np.testing.assert_allclose(new_mean[:, 6:], [[-0.95, 1.75], [0.75, -0.75]])  # shrinking and growing both braked


def test_pavb_retention_clipped_to_unit_interval():
    kf = AKKFKalmanFilter(aamd=True, pavb=True, dmne=False, alpha=1.0, beta=1e-6, gamma=5.0, eps=1.0)
    r = kf.retention(np.array([[0, 0, 2.0, 1e4, 0, 0, 0, 0]]))
    assert np.all((r >= 0) & (r <= 1))
    assert r[0, 2] == 0.0  # gamma / w = 2.5 > 1 -> clipped


def test_dmne_hand_computed():
    kf = AKKFKalmanFilter(aamd=False, pavb=False, dmne=True, kappa=4.0, size_noise=0.05)
    mean = np.array([10, 10, 10.0, 10.0, 0, 0, 0, 0])
    z = np.array([10, 10, 15.0, 10.0])  # a_meas = 1.5, a_pred = 1 -> rho = 1 + 4 * 0.25 = 2
    assert kf.noise_scale(mean, z) == pytest.approx(2.0)
    cov = np.diag(np.full(8, 0.3))
    _, s = kf.project(mean, cov, rho=2.0)
    _, s_ref = KalmanFilterXYWH().project(mean, cov)
    np.testing.assert_allclose(s - cov[:4, :4], 2 * (s_ref - cov[:4, :4]))  # S = HPH^T + rho R
    # the update trusts the anomalous measurement less than the plain filter does
    m_dmne, _ = kf.update(mean, cov, z)
    m_plain, _ = AKKFKalmanFilter(**OFF).update(mean, cov, z)
    assert 10 < m_dmne[2] < m_plain[2]
    # consistent aspect ratio: rho = 1, identical to the plain filter
    z_ok = np.array([11, 9, 12.0, 12.0])
    np.testing.assert_allclose(kf.update(mean, cov, z_ok)[0], AKKFKalmanFilter(**OFF).update(mean, cov, z_ok)[0])


@pytest.mark.parametrize(("size_noise", "gain"), [(0.05, 1.640625 / 1.890625), (0.2, 1.640625 / 5.640625)])
def test_size_noise_hand_computed(size_noise, gain):
    """w = 10 at rest, measured 12 after one prediction: the (w, vw) block of the filter by hand.

    initiate: P_w = (2 * w / 20)^2 = 1, P_vw = (10 * w / 160)^2 = 0.390625; predict: P_w + P_vw + Q_w with
    Q_w = (w / 20)^2 = 0.25 -> 1.640625; R_w = (size_noise * w)^2 = 0.25 (BoT-SORT) or 4; gain P / (P + R_w).
    """
    kf = AKKFKalmanFilter(**{**OFF, "size_noise": size_noise})
    mean, cov = kf.predict(*kf.initiate(np.array([50.0, 40.0, 10.0, 10.0])))
    post, _ = kf.update(mean, cov, np.array([51.0, 40.0, 12.0, 10.0]))
    assert post[2] == pytest.approx(10.0 + 2.0 * gain)
    assert post[3] == pytest.approx(10.0)
    # the centre's noise stays BoT-SORT's: its posterior is the plain filter's whatever the size noise
    plain, _ = KalmanFilterXYWH().update(mean, cov, np.array([51.0, 40.0, 12.0, 10.0]))
    np.testing.assert_allclose(post[[0, 1, 4, 5]], plain[[0, 1, 4, 5]])
    # the Mahalanobis gate uses the same R: S's size terms
    _, s = kf.project(mean, cov)
    assert s[2, 2] == pytest.approx(1.640625 + (size_noise * 10.0) ** 2)
    assert s[0, 0] == pytest.approx(1.640625 + 0.25)


def test_transition_used_for_mean_and_covariance():
    """P' = F P F^T + Q with the same state-dependent F as the mean."""
    kf = AKKFKalmanFilter(alpha=0.3, beta=50.0, gamma=1.0, eps=1.0, dmne=False)
    rng = np.random.default_rng(3)
    mean, cov = random_states(rng, 6)
    new_mean, new_cov = kf.multi_predict(mean, cov)
    for i in range(6):
        f = np.eye(8)
        f[:4, 4:] = np.eye(4)
        f[range(4, 8), range(4, 8)] = kf.retention(mean[i : i + 1])[0]
        q = np.diag(kf._process_noise(mean[i : i + 1])[0])
        np.testing.assert_allclose(new_mean[i], f @ mean[i], atol=1e-9)
        np.testing.assert_allclose(new_cov[i], f @ cov[i] @ f.T + q, atol=1e-9)


def test_prediction_of_states_in_any_memory_order_and_of_no_state():
    """States stacked any way (a transposed or Fortran-ordered view) predict to the same bits as C-ordered copies;
    the inputs are left as they were; an empty pool predicts to empty arrays of the state's shapes."""
    kf = AKKFKalmanFilter(alpha=0.3, beta=50.0, gamma=1.0, eps=1.0)
    mean, cov = random_states(np.random.default_rng(4), 5)
    want = kf.multi_predict(mean.copy(), cov.copy(), unobserved=np.array([True, False, True, False, False]))
    cov_f = np.asfortranarray(cov.transpose(0, 2, 1)).transpose(0, 2, 1)  # the same values, other strides
    mean_f, before = np.asfortranarray(mean), cov_f.copy()
    got = kf.multi_predict(mean_f, cov_f, unobserved=np.array([True, False, True, False, False]))
    for g, w in zip(got, want, strict=True):
        np.testing.assert_array_equal(g, w)
    np.testing.assert_array_equal(cov_f, before)
    np.testing.assert_array_equal(mean_f, mean)
    m, c = kf.multi_predict(np.zeros((0, 8)), np.zeros((0, 8, 8)))
    assert m.shape == (0, 8) and c.shape == (0, 8, 8)


def test_batched_equals_single():
    kf = AKKFKalmanFilter(alpha=0.3, beta=50.0, gamma=1.0)
    mean, cov = random_states(np.random.default_rng(11), 9)
    bm, bc = kf.multi_predict(mean, cov)
    for i in range(9):
        m, c = kf.predict(mean[i], cov[i])
        np.testing.assert_allclose(bm[i], m, atol=1e-12)
        np.testing.assert_allclose(bc[i], c, atol=1e-12)


@settings(max_examples=6, deadline=None)  # 10,000 steps each: about a second
@given(
    seed=st.integers(0, 2**31 - 1),
    alpha=st.floats(0, 1),
    beta=st.floats(0.1, 1e4),
    gamma=st.floats(0, 10),
    eps=st.floats(0.1, 10),
)
def test_covariance_stays_symmetric_psd_while_coasting(seed, alpha, beta, gamma, eps):
    """10,000 predictions with no measurement keep P symmetric positive semi-definite and finite."""
    rng = np.random.default_rng(seed)
    kf = AKKFKalmanFilter(alpha=alpha, beta=beta, gamma=gamma, eps=eps)
    m0 = np.array([rng.uniform(0, 640), rng.uniform(0, 512), rng.uniform(2, 40), rng.uniform(2, 40)])
    mean, cov = kf.initiate(m0)
    mean[4:] = rng.normal(0, 2, 4)
    means, covs = np.tile(mean, (3, 1)), np.tile(cov, (3, 1, 1))
    for _ in range(10_000):
        means, covs = kf.multi_predict(means, covs)
        means[:, 2:4] = np.maximum(means[:, 2:4], 1e-3)  # a box keeps a positive size, as tracks' boxes do
    assert np.all(np.isfinite(covs))
    np.testing.assert_allclose(covs, covs.transpose(0, 2, 1), rtol=1e-9, atol=1e-9 * np.abs(covs).max())
    assert np.linalg.eigvalsh(covs).min() >= -1e-9 * np.abs(covs).max()


def test_bad_parameters_rejected():
    with pytest.raises(ConfigError, match="alpha"):
        AKKFKalmanFilter(alpha=1.5)
    with pytest.raises(ConfigError, match="beta"):
        AKKFKalmanFilter(beta=0.0)
    with pytest.raises(ConfigError, match="eps"):
        AKKFKalmanFilter(eps=-1.0)
    with pytest.raises(TypeError):
        AKKFKalmanFilter(alpah=0.1)


def test_unobserved_aamd_mode_damps_only_the_marked_tracks():
    kf = AKKFKalmanFilter(aamd=True, aamd_mode="unobserved", pavb=False, dmne=False, alpha=0.2, beta=100.0)
    mean = np.tile([50.0, 50.0, 10.0, 10.0, 4.0, -2.0, 1.0, 1.0], (3, 1))
    r = kf.retention(mean, np.array([True, False, True]))
    np.testing.assert_allclose(r[:, :2], [[0.9, 0.9], [1.0, 1.0], [0.9, 0.9]])  # D = 0.2 * 100 / 200 on marked rows
    np.testing.assert_allclose(r[:, 2:], 1.0)
    np.testing.assert_allclose(kf.retention(mean), 1.0)  # no mask given: every track counts as observed
    new_mean, _ = kf.multi_predict(mean, np.tile(np.eye(8), (3, 1, 1)), unobserved=np.array([False, True, False]))
    np.testing.assert_allclose(new_mean[:, 4:6], [[4.0, -2.0], [3.6, -1.8], [4.0, -2.0]])
    always = AKKFKalmanFilter(aamd=True, aamd_mode="always", pavb=False, dmne=False, alpha=0.2, beta=100.0)
    np.testing.assert_allclose(always.retention(mean, np.array([False, True, False]))[:, :2], 0.9)  # mask ignored


def test_constant_parts_of_f_and_h_are_exposed_as_in_the_reference():
    """``_motion_mat`` / ``_update_mat``: the constant-velocity F and H (BoxMOT's Kalman tuning reads _motion_mat)."""
    ours, ref = AKKFKalmanFilter(), KalmanFilterXYWH()
    np.testing.assert_array_equal(ours._motion_mat, ref._motion_mat)
    np.testing.assert_array_equal(ours._update_mat, ref._update_mat)
    assert ours._update_mat.shape == (4, 8)


@pytest.mark.parametrize(("only_position", "metric"), [(True, "maha"), (False, "gaussian"), (True, "gaussian")])
def test_gating_distance_variants_equal_the_reference(only_position, metric):
    rng = np.random.default_rng(4)
    mean, cov = random_states(rng, 1)
    z = mean[:, :4] + rng.normal(0, 2, (6, 4))
    ours = AKKFKalmanFilter(**OFF).gating_distance(mean[0], cov[0], z, only_position, metric)
    ref = KalmanFilterXYWH().gating_distance(mean[0], cov[0], z, only_position, metric)
    np.testing.assert_allclose(ours, ref, rtol=1e-9)
    assert ours.shape == (6,)
    with pytest.raises(ValueError, match=r"^invalid gating metric 'l1'; expected 'maha' or 'gaussian'$"):
        AKKFKalmanFilter().gating_distance(mean[0], cov[0], z, metric="l1")


def test_integer_and_float32_inputs_are_computed_in_float64():
    kf = AKKFKalmanFilter(alpha=0.3, beta=50.0, gamma=1.0)
    mean_i, cov_i = kf.initiate(np.array([50, 40, 10, 9]))
    mean_f, cov_f = kf.initiate(np.array([50.0, 40.0, 10.0, 9.0]))
    assert mean_i.dtype == np.float64
    np.testing.assert_array_equal(mean_i, mean_f)
    np.testing.assert_array_equal(cov_i, cov_f)
    mean, cov = random_states(np.random.default_rng(8), 5)
    m32, c32 = mean.astype(np.float32), cov.astype(np.float32)
    got = kf.multi_predict(m32, c32)
    exact = kf.multi_predict(m32.astype(np.float64), c32.astype(np.float64))
    for a, b in zip(got, exact, strict=True):
        assert a.dtype == np.float64
        np.testing.assert_array_equal(a, b)
    z32 = np.array([51.3, 40.2, 10.4, 9.1], np.float32)
    dmne = AKKFKalmanFilter(dmne=True, kappa=4.0)  # the aspect ratio of a float32 box, taken in float64
    up = dmne.update(mean_f, cov_f, z32)
    np.testing.assert_array_equal(up[0], dmne.update(mean_f, cov_f, z32.astype(np.float64))[0])


def test_dmne_scale_uses_the_predicted_aspect_ratio():
    kf = AKKFKalmanFilter(aamd=False, pavb=False, dmne=True, kappa=4.0)
    mean = np.array([0, 0, 20.0, 10.0, 0, 0, 0, 0])  # a_pred = 2
    assert kf.noise_scale(mean, np.array([0, 0, 30.0, 10.0])) == pytest.approx(1 + 4 * 0.5**2)  # a_meas = 3
    assert kf.noise_scale(mean, np.array([0, 0, 10.0, 10.0])) == pytest.approx(1 + 4 * 0.5**2)  # a_meas = 1


def test_update_with_confidence_scales_the_measurement_noise():
    kf = AKKFKalmanFilter(**OFF)
    mean, cov = random_states(np.random.default_rng(2), 1)
    mean, cov = mean[0], cov[0]
    z = mean[:4] + np.array([2.0, -1.0, 0.5, 0.3])
    _, s = kf.project(mean, cov, confidence=0.9)  # R scaled by 1 - 0.9
    gain = np.linalg.solve(s, cov[:4]).T
    expected = mean + gain @ (z - mean[:4])
    np.testing.assert_allclose(kf.update(mean, cov, z, confidence=0.9)[0], expected, rtol=1e-9)
    assert not np.allclose(kf.update(mean, cov, z)[0], expected)


def test_dmne_off_noise_scale_is_1_of_the_states_leading_shape():
    kf = AKKFKalmanFilter(dmne=False)
    box = np.array([10.0, 20.0, 8.0, 6.0])
    state = np.r_[box * [1, 1, 1, 2], np.zeros(4)]  # predicted aspect 2/3 of the measured one: rho > 1 with DMNE
    assert kf.noise_scale(state, box) == 1.0 and np.shape(kf.noise_scale(state, box)) == ()
    for lead in ((5,), (2, 3)):  # strict: a scalar 1 does not pass for an array of ones
        many = np.broadcast_to(state, (*lead, 8))
        rho = kf.noise_scale(many, np.broadcast_to(box, (*lead, 4)))
        np.testing.assert_array_equal(rho, np.ones(lead), strict=True)
    assert AKKFKalmanFilter(dmne=True, kappa=1.0).noise_scale(state, box) > 1.0


def test_multi_update_of_float32_inputs_equals_that_of_their_float64_values():
    """Every input is taken in float64 first: float32 states, boxes and scores give the float64 result bit for bit."""
    kf = AKKFKalmanFilter()
    rng = np.random.default_rng(4)
    boxes = np.column_stack([rng.uniform(0, 600, (5, 2)), rng.uniform(3, 30, (5, 2))]).astype(np.float32)
    mean, cov = (np.array(x) for x in zip(*(kf.initiate(b) for b in boxes.astype(np.float64)), strict=True))
    mean, cov = kf.multi_predict(mean, cov)
    z = (boxes + rng.normal(0, 0.7, boxes.shape)).astype(np.float32)
    conf = np.array([0.1, 0.2, 0.35, 0.7, 0.9], np.float32)  # 1 - conf is inexact in float32 below 0.5
    f32 = kf.multi_update(mean.astype(np.float32), cov.astype(np.float32), z, conf)
    f64 = kf.multi_update(mean.astype(np.float32).astype(np.float64), cov.astype(np.float32).astype(np.float64),
                          z.astype(np.float64), conf.astype(np.float64))
    for a, b in zip(f32, f64, strict=True):
        assert a.dtype == np.float64
        np.testing.assert_array_equal(a, b)
