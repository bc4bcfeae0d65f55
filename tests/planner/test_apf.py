"""Tests for planner.control.apf: attraction, Khatib repulsion, goal factors, clipping."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from planner.control.apf import (
    MIN_RHO,
    attractive_force,
    beam_weights,
    clip_norm,
    repulsive_force,
    repulsive_force_at,
)

PROPS = settings(max_examples=150, deadline=None)
Q0 = np.array([1.3, -0.7])  # deliberately not the origin: obstacle coordinates must matter


def khatib(eta: float, rho: float, rho0: float) -> float:
    """|F| of one obstacle point, written out from the note."""
    return eta * (1.0 / rho - 1.0 / rho0) / rho**2 if rho <= rho0 else 0.0


def both(q: np.ndarray, pts: np.ndarray, **kw: object) -> tuple[np.ndarray, np.ndarray]:
    """The vectorised and the compiled single-point repulsion (same arguments)."""
    w = kw.pop("weights", None)
    w_at = np.ones(len(pts)) if w is None else np.asarray(w, dtype=np.float64)
    a = repulsive_force(q, pts, weights=w, **kw)  # type: ignore[arg-type]
    b = repulsive_force_at(q, pts, weights=w_at, **kw)  # type: ignore[arg-type]
    return a, b


# ------------------------------------------------------------------------------- attraction


def test_attraction_quadratic_inside_the_conic_distance() -> None:
    f = attractive_force([2.5, 4.0], [3.0, 4.0], k_att=2.0, conic_distance=1.0)
    np.testing.assert_allclose(f, [1.0, 0.0], atol=1e-15)
    f = attractive_force([0.0, 0.0], [0.3, -0.4], k_att=1.5, conic_distance=1.0)
    np.testing.assert_allclose(f, [0.45, -0.6], atol=1e-15)
    # exactly at d*: still quadratic (k d*)
    f = attractive_force([0.0, 0.0], [0.0, 1.0], k_att=3.0, conic_distance=1.0)
    np.testing.assert_allclose(f, [0.0, 3.0], atol=1e-15)


@pytest.mark.parametrize("dist", [1.0001, 2.0, 5.0, 50.0])
def test_attraction_constant_magnitude_beyond_the_conic_distance(dist: float) -> None:
    d = np.array([0.6, 0.8])
    q = np.array([-1.0, 2.0])
    f = attractive_force(q, q + dist * d, k_att=2.0, conic_distance=1.0)
    assert np.hypot(*f) == pytest.approx(2.0, rel=1e-12)
    np.testing.assert_allclose(f / np.hypot(*f), d, atol=1e-12)


def test_attraction_is_continuous_at_the_conic_distance() -> None:
    below = attractive_force([0.0, 0.0], [0.75 - 1e-9, 0.0], k_att=1.5, conic_distance=0.75)
    above = attractive_force([0.0, 0.0], [0.75 + 1e-9, 0.0], k_att=1.5, conic_distance=0.75)
    np.testing.assert_allclose(below, above, atol=1e-8)


def test_attraction_at_the_target_is_zero_and_vectorised() -> None:
    assert np.all(attractive_force([1.0, 1.0], [1.0, 1.0], k_att=2.0, conic_distance=1.0) == 0)
    xs, ys = np.meshgrid(np.linspace(-3, 3, 7), np.linspace(-2, 2, 5))
    q = np.stack([xs, ys], axis=-1)
    f = attractive_force(q, [0.5, 0.25], k_att=1.2, conic_distance=0.8)
    assert f.shape == (5, 7, 2)
    for iy in range(5):
        for ix in range(7):
            one = attractive_force(q[iy, ix], [0.5, 0.25], k_att=1.2, conic_distance=0.8)
            np.testing.assert_allclose(f[iy, ix], one, atol=1e-15)


# ------------------------------------------------------------------------------- repulsion


@pytest.mark.parametrize("rho", [0.05, 0.1, 0.2, 0.3, 0.449])
def test_khatib_single_point_exact(rho: float) -> None:
    eta, rho0 = 8.0, 0.45
    pts = np.array([Q0 + [rho, 0.0]])  # obstacle straight to +x of the robot
    for f in both(Q0, pts, eta=eta, rho0=rho0):
        np.testing.assert_allclose(f, [-khatib(eta, rho, rho0), 0.0], rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("rho", [0.45, 0.4500001, 0.6, 3.0, 100.0])
def test_khatib_zero_at_and_beyond_rho0(rho: float) -> None:
    pts = np.array([Q0 + [0.0, rho]])
    for f in both(Q0, pts, eta=8.0, rho0=0.45):
        assert np.all(f == 0.0)


@pytest.mark.parametrize("deg", range(0, 360, 30))
def test_khatib_direction_in_the_world_frame(deg: int) -> None:
    """A point at angle a of the robot pushes along a + pi, wherever the robot stands."""
    a = math.radians(deg)
    u = np.array([math.cos(a), math.sin(a)])
    rho, eta, rho0 = 0.25, 5.0, 0.6
    pts = np.array([Q0 + rho * u])
    expected = -khatib(eta, rho, rho0) * u
    for f in both(Q0, pts, eta=eta, rho0=rho0):
        np.testing.assert_allclose(f, expected, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize(
    ("offset", "push"),
    [
        ((0.0, 0.2), (0.0, -1.0)),  # on the left (+y): pushes right
        ((0.0, -0.2), (0.0, 1.0)),  # on the right: pushes left
        ((0.2, 0.0), (-1.0, 0.0)),  # ahead (+x): pushes back
        ((-0.2, 0.0), (1.0, 0.0)),  # behind: pushes forward
    ],
)
def test_point_on_each_side_pushes_away(
    offset: tuple[float, float], push: tuple[float, float]
) -> None:
    pts = np.array([Q0 + offset])
    for f in both(Q0, pts, eta=1.0, rho0=0.5):
        n = np.hypot(*f)
        assert n == pytest.approx(khatib(1.0, 0.2, 0.5))
        np.testing.assert_allclose(f / n, push, atol=1e-12)


def test_khatib_is_minus_the_gradient_of_the_potential() -> None:
    eta, rho0 = 3.0, 0.8
    p = np.array([0.4, -0.2])

    def u(q: np.ndarray) -> float:
        rho = float(np.hypot(*(q - p)))
        return 0.5 * eta * (1 / rho - 1 / rho0) ** 2 if rho <= rho0 else 0.0

    q = np.array([0.1, 0.15])
    h = 1e-6
    grad = np.array(
        [(u(q + [h, 0]) - u(q - [h, 0])) / (2 * h), (u(q + [0, h]) - u(q - [0, h])) / (2 * h)]
    )
    for f in both(q, p[None, :], eta=eta, rho0=rho0):
        np.testing.assert_allclose(f, -grad, rtol=1e-6)


def test_repulsion_sums_over_points_with_weights() -> None:
    rng = np.random.default_rng(3)
    pts = Q0 + rng.uniform(-0.5, 0.5, size=(25, 2))
    w = rng.uniform(0.0, 2.0, size=25)
    total = np.zeros(2)
    for p, wi in zip(pts, w, strict=True):
        d = Q0 - p
        rho = float(np.hypot(*d))
        total += wi * khatib(2.0, rho, 0.4) * d / rho
    for f in both(Q0, pts, eta=2.0, rho0=0.4, weights=w):
        np.testing.assert_allclose(f, total, rtol=1e-10, atol=1e-12)
    # weights scale linearly, and default to one
    for f2, f1 in zip(
        both(Q0, pts, eta=2.0, rho0=0.4, weights=3 * w),
        both(Q0, pts, eta=2.0, rho0=0.4, weights=w),
        strict=True,
    ):
        np.testing.assert_allclose(f2, 3 * f1, rtol=1e-12, atol=1e-12)
    for a, b in zip(
        both(Q0, pts, eta=2.0, rho0=0.4),
        both(Q0, pts, eta=2.0, rho0=0.4, weights=np.ones(25)),
        strict=True,
    ):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)


def test_symmetric_points_cancel() -> None:
    pts = np.array([Q0 + [0.2, 0.0], Q0 - [0.2, 0.0], Q0 + [0.0, 0.3], Q0 - [0.0, 0.3]])
    for f in both(Q0, pts, eta=4.0, rho0=0.5):
        np.testing.assert_allclose(f, [0.0, 0.0], atol=1e-12)


def test_repulsion_is_linear_in_eta_and_empty_inputs_give_zero() -> None:
    pts = np.array([Q0 + [0.1, 0.05]])
    a, _ = both(Q0, pts, eta=1.0, rho0=0.5)
    b, _ = both(Q0, pts, eta=7.0, rho0=0.5)
    np.testing.assert_allclose(b, 7.0 * a, rtol=1e-12)
    for f in both(Q0, np.zeros((0, 2)), eta=1.0, rho0=0.5):
        assert f.shape == (2,) and np.all(f == 0)
    for f in both(Q0, pts, eta=0.0, rho0=0.5):
        assert np.all(f == 0)


def test_point_on_the_robot_is_finite() -> None:
    pts = np.array([Q0, Q0 + [MIN_RHO / 2, 0.0]])
    for f in both(Q0, pts, eta=1.0, rho0=0.5):
        assert np.all(np.isfinite(f))


def test_vectorised_over_many_positions() -> None:
    pts = np.array([[0.0, 0.0], [0.5, 0.2], [-0.3, 0.4]])
    xs, ys = np.meshgrid(np.linspace(-1, 1, 9), np.linspace(-1, 1, 6))
    q = np.stack([xs, ys], axis=-1)
    w = np.array([0.5, 1.0, 2.0])
    f = repulsive_force(q, pts, eta=2.0, rho0=0.7, weights=w, goal=[0.2, 0.1], goal_factor="exp")
    assert f.shape == (6, 9, 2)
    for iy in range(6):
        for ix in range(9):
            one = repulsive_force_at(
                q[iy, ix], pts, eta=2.0, rho0=0.7, weights=w, goal=[0.2, 0.1], goal_factor="exp"
            )
            np.testing.assert_allclose(f[iy, ix], one, rtol=1e-12, atol=1e-12)


# ----------------------------------------------------------------------------- goal factors


@pytest.mark.parametrize("d_goal", [0.0, 0.05, 0.3, 1.0, 3.0])
def test_exp_goal_factor(d_goal: float) -> None:
    alpha = 4.0
    pts = np.array([Q0 + [0.0, 0.2]])
    goal = Q0 + [d_goal, 0.0]
    plain, _ = both(Q0, pts, eta=5.0, rho0=0.5)
    factor = 1.0 - math.exp(-alpha * d_goal**2)
    for f in both(Q0, pts, eta=5.0, rho0=0.5, goal=goal, goal_factor="exp", alpha_goal=alpha):
        np.testing.assert_allclose(f, plain * factor, rtol=1e-12, atol=1e-15)
    if d_goal == 0.0:
        for f in both(Q0, pts, eta=5.0, rho0=0.5, goal=goal, goal_factor="exp"):
            assert np.all(f == 0.0)


def test_goal_factor_off_or_without_goal_is_plain_khatib() -> None:
    pts = np.array([Q0 + [0.1, 0.2]])
    plain, _ = both(Q0, pts, eta=5.0, rho0=0.5)
    for f in both(Q0, pts, eta=5.0, rho0=0.5, goal=Q0, goal_factor="off"):
        np.testing.assert_allclose(f, plain, rtol=1e-15)
    for f in both(Q0, pts, eta=5.0, rho0=0.5, goal=None, goal_factor="exp"):
        np.testing.assert_allclose(f, plain, rtol=1e-15)


@pytest.mark.parametrize("n", [0.5, 1.0, 2.0, 3.0])
def test_ge_cui_formula(n: float) -> None:
    eta, rho0, rho = 6.0, 0.5, 0.2
    obstacle_dir = np.array([0.0, 1.0])  # obstacle on the +y side
    pts = np.array([Q0 + rho * obstacle_dir])
    goal = Q0 + np.array([1.2, -0.5])  # rho_g = 1.3
    rho_g = 1.3
    u_goal = np.array([1.2, -0.5]) / rho_g
    inv = 1.0 / rho - 1.0 / rho0
    f1 = eta * inv * rho_g**n / rho**2 * (-obstacle_dir)
    f2 = 0.5 * n * eta * inv**2 * rho_g ** (n - 1) * u_goal
    for f in both(Q0, pts, eta=eta, rho0=rho0, goal=goal, goal_factor="ge_cui", ge_cui_n=n):
        np.testing.assert_allclose(f, f1 + f2, rtol=1e-12)


def test_ge_cui_sums_f2_over_weighted_points() -> None:
    pts = np.array([Q0 + [0.2, 0.0], Q0 - [0.2, 0.0], Q0 + [0.0, 0.9]])  # last one out of range
    w = np.array([0.5, 2.0, 1.0])
    goal = Q0 + np.array([0.0, 2.0])
    inv = 1.0 / 0.2 - 1.0 / 0.5
    f1 = 3.0 * inv / 0.2**2 * (0.5 * np.array([-1.0, 0.0]) + 2.0 * np.array([1.0, 0.0]))
    expected = f1 * 2.0**2 + 0.5 * 2.0 * 3.0 * (2.5 * inv**2) * 2.0 * np.array([0.0, 1.0])
    for f in both(Q0, pts, eta=3.0, rho0=0.5, weights=w, goal=goal, goal_factor="ge_cui"):
        np.testing.assert_allclose(f, expected, rtol=1e-12)


@pytest.mark.parametrize("n", [0.5, 0.9, 1.0, 2.0, 5.0])
def test_ge_cui_at_the_goal_is_zero_and_finite(n: float) -> None:
    """At the goal both terms vanish: rho_g^n -> 0 and the goal direction is undefined.
    (With n < 1 the F2 term rho_g^(n-1) used to divide by zero here.)"""
    pts = np.array([Q0 + [0.0, 0.2]])
    for f in both(Q0, pts, eta=5.0, rho0=0.5, goal=Q0.copy(), goal_factor="ge_cui", ge_cui_n=n):
        assert np.all(np.isfinite(f))
        np.testing.assert_allclose(f, [0.0, 0.0], atol=1e-12)


def test_unknown_goal_factor_raises() -> None:
    pts = np.array([Q0 + [0.0, 0.2]])
    with pytest.raises(ValueError, match="goal_factor"):
        repulsive_force(Q0, pts, eta=1.0, rho0=0.5, goal=Q0, goal_factor="bogus")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="goal_factor"):
        repulsive_force_at(
            Q0,
            pts,
            eta=1.0,
            rho0=0.5,
            weights=np.ones(1),
            goal=Q0,
            goal_factor="bogus",  # type: ignore[arg-type]
        )


# ------------------------------------------------------------------ compiled == vectorised

coord = st.floats(-2.0, 2.0, allow_nan=False)


@PROPS
@given(
    q=arrays(np.float64, 2, elements=coord),
    pts=st.integers(0, 30).flatmap(lambda m: arrays(np.float64, (m, 2), elements=coord)),
    data=st.data(),
    eta=st.floats(0.0, 50.0),
    rho0=st.floats(0.05, 3.0),
    goal=arrays(np.float64, 2, elements=coord),
    goal_factor=st.sampled_from(["off", "exp", "ge_cui"]),
    alpha=st.floats(0.01, 100.0),
    n=st.floats(0.5, 5.0),
)
@pytest.mark.slow
def test_compiled_single_point_equals_vectorised(
    q: np.ndarray,
    pts: np.ndarray,
    data: st.DataObject,
    eta: float,
    rho0: float,
    goal: np.ndarray,
    goal_factor: str,
    alpha: float,
    n: float,
) -> None:
    w = data.draw(arrays(np.float64, len(pts), elements=st.floats(0.0, 1.0)))
    kw = dict(eta=eta, rho0=rho0, goal=goal, goal_factor=goal_factor, alpha_goal=alpha, ge_cui_n=n)
    vec = repulsive_force(q, pts, weights=w, **kw)  # type: ignore[arg-type]
    one = repulsive_force_at(q, pts, weights=w, **kw)  # type: ignore[arg-type]
    assert vec.shape == one.shape == (2,)
    assert np.all(np.isfinite(vec)) and np.all(np.isfinite(one))
    # scale of the terms that are summed (cancellation can leave a tiny total)
    scale = 0.0
    for p, wi in zip(pts, w, strict=True):
        f_i = repulsive_force(q, p[None, :], weights=wi[None], **kw)  # type: ignore[arg-type]
        scale += float(np.hypot(f_i[0], f_i[1]))
    np.testing.assert_allclose(one, vec, rtol=1e-9, atol=1e-9 * scale + 1e-12)


# ---------------------------------------------------------------------------- clip / weights


def test_clip_norm() -> None:
    f = np.array([[3.0, 4.0], [0.3, 0.4], [0.0, 0.0], [-6.0, 8.0], [1.0, 0.0]])
    out = clip_norm(f, 1.0)
    np.testing.assert_allclose(out[0], [0.6, 0.8], rtol=1e-15)
    np.testing.assert_allclose(out[1], [0.3, 0.4], rtol=1e-15)
    assert np.all(out[2] == 0.0)
    np.testing.assert_allclose(out[3], [-0.6, 0.8], rtol=1e-15)
    np.testing.assert_allclose(out[4], [1.0, 0.0], rtol=1e-15)  # exactly at the limit
    assert np.all(np.hypot(out[:, 0], out[:, 1]) <= 1.0 + 1e-15)
    one = clip_norm([30.0, -40.0], 5.0)
    assert one.shape == (2,)
    np.testing.assert_allclose(one, [3.0, -4.0], rtol=1e-15)
    # input not modified
    assert f[0, 0] == 3.0


@pytest.mark.parametrize("count", [8, 90, 360, 1024])
def test_beam_weights_sum_to_one_over_the_full_circle(count: int) -> None:
    w = beam_weights(2 * math.pi / count, count)
    assert w.shape == (count,)
    assert float(np.sum(w)) == pytest.approx(1.0, rel=1e-12)
    assert np.all(beam_weights(-2 * math.pi / count, count) == w)


def test_beam_weights_make_the_field_independent_of_the_beam_count() -> None:
    """A wall sampled by 90 or by 720 beams gives about the same force."""
    forces = []
    for count in (90, 720):
        a = np.linspace(-math.pi, math.pi, count, endpoint=False)
        inc = 2 * math.pi / count
        # wall y = 0.3 seen from the origin: hits at x = 0.3 cot(a) for beams pointing up
        up = a[(a > 0.05) & (a < math.pi - 0.05)]
        pts = np.stack([0.3 / np.tan(up), np.full(up.shape, 0.3)], axis=1)
        w = beam_weights(inc, len(pts))
        forces.append(repulsive_force_at(np.zeros(2), pts, eta=1.0, rho0=0.6, weights=w))
    assert forces[0][1] < 0
    np.testing.assert_allclose(forces[0], forces[1], rtol=0.05, atol=1e-9)
