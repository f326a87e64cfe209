"""The brush agent of §7.4: shapes, state features, reward, actions and the training env."""

import math

import numpy as np
import pytest

from statrl_drake.sumie import brush as B
from statrl_drake.sumie import env as E
from statrl_drake.sumie import shapes as S


@pytest.fixture(scope="module")
def band():
    return S.straight_band(half_width=10.0, length=120.0)


@pytest.fixture(scope="module")
def band_bank(band):
    return B.ShapeBank.of([band])


def test_band_axis_is_the_centre_line(band):
    # The band is horizontal, centred at y = 80 (size 160), from x ~ 20 to x ~ 140.
    assert np.allclose(band.axis[:, 1], 80.0, atol=0.3)
    assert np.all(np.diff(band.axis[:, 0]) > 0)
    inner = slice(30, -30)  # away from the round caps
    assert np.allclose(band.half_width[inner], 10.0, atol=0.6)
    assert np.allclose(band.left_width[inner], band.right_width[inner], atol=0.5)
    assert np.allclose(band.kappa[inner], 0.0, atol=1e-3)  # an r = 50 px arc has ~0.06


def test_arc_has_the_sign_and_size_of_its_curvature():
    radius = 50.0
    turn = 1.5
    left = S.compose([S.PartProfile(radius * turn, (turn, turn), (8, 8))], heading=0.0)
    right = S.compose([S.PartProfile(radius * turn, (-turn, -turn), (8, 8))], heading=0.0)
    mid = slice(30, -30)
    assert np.allclose(left.curvature[mid], 1.0 / radius, rtol=0.1)
    # The book's sign: left-curved negative, right-curved positive.
    expected = (2 / math.pi) * math.atan(0.05 * math.sqrt(left.size[0] / radius))
    assert np.allclose(left.kappa[mid], -expected, rtol=0.1)
    assert np.allclose(right.kappa[mid], expected, rtol=0.1)


def test_library_and_new_shapes_are_disjoint_and_cover_the_styles():
    lib = S.training_library()
    assert len(lib) == 80 and len({s.name for s in lib}) == 80
    assert {s.ink_style for s in lib} == set(S.INK_STYLES)
    new = S.new_shapes(6)
    assert not {s.name for s in new} & {s.name for s in lib}
    for s in lib[:5] + new:
        # start and end points lie inside, on the axis
        assert s.mask[int(round(s.start[1])), int(round(s.start[0]))] > 0
        assert s.mask[int(round(s.end[1])), int(round(s.end[0]))] > 0


def _state_at(bank, xy, heading, radius, style="upright"):
    st = B.start_state(bank, [0], style)
    st.centre[:] = xy
    idx, s, th, delta = bank.nearest(st.shape, st.centre)
    st.near[:], st.arc[:], st.axis_angle[:], st.delta[:] = idx, s, th, delta
    st.heading[:] = heading
    st.velocity_angle[:] = heading
    st.radius[:] = radius
    return st


def test_features_on_the_band(band_bank):
    on_axis = B.features(band_bank, _state_at(band_bank, [[80.0, 80.0]], 0.0, 10.0))[0]
    assert on_axis[0] == pytest.approx(0, abs=1e-6) and on_axis[2] == pytest.approx(0, abs=0.05)
    assert on_axis[3] == 0 and on_axis[4] == 0
    # 6 px left of the axis (screen-left facing +x is up, y smaller) with r = 4: d = +1.5.
    off = B.features(band_bank, _state_at(band_bank, [[80.0, 74.0]], 0.3, 4.0))[0]
    assert off[2] == pytest.approx(1.5, abs=0.05) and abs(off[2]) > 1
    assert off[1] == pytest.approx(0.3, abs=1e-6)
    right = B.features(band_bank, _state_at(band_bank, [[80.0, 89.0]], 0.0, 3.0))[0]
    assert right[2] == pytest.approx(-2.0)  # clipped


def test_posture_change_and_location_energy():
    assert B.posture_change(np.array([0.0]), np.array([0.0]))[0] == 1.0
    assert B.posture_change(np.array([1.0]), np.array([1.0]))[0] == 0.0
    assert B.posture_change(np.array([1.0]), np.array([-1.0]))[0] == 1.0
    assert B.posture_change(np.array([2.0]), np.array([1.0]))[0] == pytest.approx(1 / 9)
    inside = B.location_energy(np.array([0.2]), np.array([0.5]), "upright")[0]
    over = B.location_energy(np.array([0.2]), np.array([1.5]), "upright")[0]
    assert inside == pytest.approx(0.5 * 0.2 + 0.5 * 0.5)
    assert over == pytest.approx(0.5 * 0.2 + 0.5 * (1.5 + 5))


def test_reward_is_zero_when_blocked_or_moving_into_covered_region(band_bank):
    st = B.start_state(band_bank, [0, 0, 0], "upright")
    # Forward three times, then straight back (onto painted paper), then into the wall.
    for _ in range(3):
        st, _, r1, b1, _ = B.step(band_bank, st, np.zeros(3), "upright")
        assert np.all(r1 > 0) and not b1.any()
    back, feats, r_back, b_back, _ = B.step(band_bank, st.select([0]), [math.pi], "upright")
    assert not b_back[0] and feats[0, 5] == 0 and r_back[0] == 0
    wall = st.select([0])
    wall.radius[:] = 60.0  # a move of 20 px across the 20 px band leaves the shape
    _, _, r_wall, b_wall, _ = B.step(band_bank, wall, [math.pi / 2], "upright")
    assert b_wall[0] and r_wall[0] == 0


def test_blocked_move_keeps_the_footprint(band_bank):
    st = B.start_state(band_bank, [0], "upright")
    st.radius[:] = 60.0
    new, _, _, blocked, _ = B.step(band_bank, st, [math.pi / 2], "upright")
    assert blocked[0]
    for name in ("centre", "radius", "tip", "heading"):
        assert np.array_equal(getattr(new, name), getattr(st, name))


def _axis_policy():
    policy = E.initial_policy()
    policy.params = np.r_[np.zeros(6), 0.1]
    return policy


def test_upright_keeps_the_tip_on_the_axis_and_the_stroke_inside(band):
    strokes = E.draw([band], _axis_policy(), "upright", reward="capped")
    s = strokes[0]
    assert s.finished and not s.blocked.any()
    assert np.allclose(s.tips[:, 1], 80.0, atol=0.3)
    # the circles stay inside the shape
    sdf = band.signed_distance
    for c, r in zip(s.centres, s.radii, strict=True):
        assert S.sample_bilinear(sdf, c) >= r - 1e-6
    assert np.all(s.rewards[:-1] == 1.0)
    # The same stroke, graded: every move earns something, none the full 1.
    graded = E.draw([band], _axis_policy(), "upright", reward="graded")[0]
    assert np.array_equal(graded.centres, s.centres)
    assert np.all((graded.rewards > 0.5) & (graded.rewards < 1.0))


def test_graded_reward_is_the_bounded_quotient():
    new = np.array([[0.2, 0.1, 0.4, 0.1, -0.05, 1.0]])
    old = np.array([[0.1, 0.1, 0.2, 0.0, 0.0, 1.0]])
    # E_location = 0.5 * 0.2 + 0.5 * 0.4; Delta omega = Delta d = 1/9, Delta phi = 0.
    energy = 0.3 + (1 / 9 + 0 + 1 / 9) / 3
    q = 2.15 / energy
    no = np.zeros(1, bool)
    graded = B.reward_of(new, old, no, "upright", "graded")[0]
    assert graded == pytest.approx(q / (1 + q), rel=1e-12)
    assert B.reward_of(new, old, no, "upright", "capped")[0] == 1.0  # q ~ 5.8
    # the zero cases: blocked, or moving into a covered region
    assert B.reward_of(new, old, np.ones(1, bool), "upright", "graded")[0] == 0.0
    covered = new.copy()
    covered[0, 5] = 0.0
    assert B.reward_of(covered, old, no, "upright", "graded")[0] == 0.0
    with pytest.raises(ValueError, match="reward"):
        B.reward_of(new, old, no, "upright", "clipped")


def test_graded_reward_stays_below_one():
    rng = np.random.default_rng(0)
    n = 20000
    pick = rng.integers(0, 3, size=(2, n, 3))  # exact zeros, tiny and ordinary values
    vals = rng.uniform(-2, 2, size=(2, n, 3)) * np.array([0.0, 1e-6, 1.0])[pick]
    kappa = rng.uniform(-1, 1, size=(2, n, 2))
    feats = np.concatenate([vals, kappa, np.ones((2, n, 1))], 2)
    feats[1, : n // 2] = feats[0, : n // 2]  # half the moves change nothing
    for style in B.STYLES:
        r = B.reward_of(feats[0], feats[1], np.zeros(n, bool), style, "graded")
        assert np.all(np.isfinite(r)) and np.all((r > 0) & (r < 1))
        capped = B.reward_of(feats[0], feats[1], np.zeros(n, bool), style, "capped")
        assert np.all(r <= capped)


def test_following_the_axis_stays_inside_curved_shapes():
    lib = S.training_library()[::13]
    for style in B.STYLES:
        for shape, s in zip(lib, E.draw(lib, _axis_policy(), style), strict=True):
            assert s.finished and not s.blocked.any()
            inside = S.sample_bilinear(shape.signed_distance, s.centres)
            assert np.all(inside > 0)


def test_oblique_tip_touches_the_left_boundary(band):
    s = E.draw([band], _axis_policy(), "oblique")[0]
    # Facing +x the left side is y < 80; the boundary there is at y ~ 70.
    assert np.allclose(s.tips[1:-2, 1], 80.0 - band.left_width[50], atol=0.6)


def test_env_rollout_shapes_and_determinism():
    lib = S.training_library()[:6]
    episodes = []
    for _ in range(2):
        env = E.BrushEnv(lib, "upright")
        episodes.append(env.rollout(E.initial_policy(), 7, 5, np.random.default_rng(3)))
    a, b = episodes
    assert a.states.shape == (7, 6, 6) and a.actions.shape == (7, 5, 1)
    assert np.array_equal(a.states, b.states) and np.array_equal(a.rewards, b.rewards)
    assert np.all((a.rewards >= 0) & (a.rewards < 1))


def test_bad_inputs_raise(band_bank):
    with pytest.raises(ValueError, match="style"):
        B.start_state(band_bank, [0], "sideways")
    st = B.start_state(band_bank, [0], "upright")
    with pytest.raises(ValueError, match="turning angles"):
        B.step(band_bank, st, [np.nan], "upright")
    with pytest.raises(ValueError, match="ink_style"):
        S.StrokeShape.from_mask(np.ones((5, 5)), np.zeros((2, 2)), ink_style="wet")


def test_drake_system_and_numpy_path_draw_the_same_stroke():
    from statrl_drake.sumie.system import draw_in_diagram

    shape = S.training_library()[22]
    policy = E.policy_with([0.0, -0.3, 0.6, 0.0, 0.0, 0.0, 0.3])
    for style in B.STYLES:
        numpy_stroke = E.draw(
            [shape], policy, style, rng=np.random.default_rng(5), max_steps=12, greedy=False
        )[0]
        drake_stroke = draw_in_diagram(shape, policy, style, np.random.default_rng(5), 12)
        assert numpy_stroke.centres.shape == drake_stroke.centres.shape
        assert np.array_equal(numpy_stroke.centres, drake_stroke.centres)
        assert np.array_equal(numpy_stroke.tips, drake_stroke.tips)
        assert np.array_equal(numpy_stroke.rewards, drake_stroke.rewards)
        # a different seed gives a different stroke
        other = draw_in_diagram(shape, policy, style, np.random.default_rng(6), 12)
        assert not np.array_equal(other.centres, drake_stroke.centres)


def test_rendering_is_deterministic_and_looks_like_ink(band):
    from statrl_drake.sumie.render import Canvas, stroke_picture

    s = E.draw([band], _axis_policy(), "upright")[0]
    a = stroke_picture(band, s.centres, s.radii, s.tips, seed=4)
    b = stroke_picture(band, s.centres, s.radii, s.tips, seed=4)
    assert np.array_equal(a, b) and a.shape == (160, 160, 3) and a.dtype == np.uint8
    c = Canvas(160, 160, seed=4)
    c.paint(s.centres, s.radii, s.tips, style="full_ink", seed=4)
    grey = c.image().mean(axis=2)
    inside = band.mask > 0
    # ink inside the shape, paper outside; anti-aliased: intermediate tones on the edge
    assert grey[inside].mean() < 110 and grey[~inside].mean() > 200
    edge = (grey > 60) & (grey < 200)
    assert edge.sum() > 50
    # the ink fades along the stroke: the start is darker than the end region
    start = grey[70:90, 25:45].mean()
    end = grey[70:90, 115:135].mean()
    assert start < end


def test_dp_return_and_cost_grow_sensibly():
    from statrl_drake.sumie import dp

    bank = B.ShapeBank.of([S.new_shapes(1)[0]])
    small = dp.dp_stroke(bank, 0, "upright", 3, n_moves=10)
    big = dp.dp_stroke(bank, 0, "upright", 15, n_moves=10)
    limit = np.sum(0.99 ** np.arange(10))
    assert big.rewards.shape == (10,) and 0 <= big.discounted_return(0.99) <= limit + 1e-9
    # evaluating the DP's own footprints reproduces its rewards
    again, _, _ = dp.evaluate_footprints(bank, 0, "upright", big.centres)
    assert np.array_equal(again, big.rewards)
    assert small.n_candidates == 3 and big.n_candidates == 15
    # the capped reading: the DP scores its stroke with the reward it optimised
    capped = dp.dp_stroke(bank, 0, "upright", 15, n_moves=10, reward="capped")
    again, _, _ = dp.evaluate_footprints(bank, 0, "upright", capped.centres, reward="capped")
    assert np.array_equal(again, capped.rewards) and np.all(capped.rewards <= 1.0)
    assert np.all(big.rewards < 1.0)


def test_reinforce_learns_to_paint_the_queue():
    lib = S.training_library(n=8)
    result = E.train(
        lib,
        "upright",
        n_iterations=8,
        n_episodes=60,
        horizon=16,
        learning_rate=0.3,
        rng=np.random.default_rng(0),
    )
    limit = np.sum(0.99 ** np.arange(16))
    assert result.returns[0] < 0.6 * limit
    assert result.returns[-1] > result.returns[0] + 0.2 * limit
    assert result.final_params[-1] < 2.0  # the deviation shrinks from the book's 2


def test_photo_conversion_makes_strokes_and_a_painting():
    from statrl_drake.sumie import photo

    rgb = photo.sample_photo(64)
    labels, tones = photo.segment(rgb, 3, seed=1)
    assert labels.shape == rgb.shape[:2] and set(np.unique(labels)) == {0, 1, 2}
    assert np.all(np.diff(tones) > 0)  # 0 is the darkest
    strokes = photo.convert(rgb, n_levels=3, max_half_width=4.0, min_area=20, seed=1)
    assert len(strokes.shapes) >= 3 and set(strokes.layers) <= {0, 1}
    painting = photo.paint(strokes, _axis_policy(), max_steps=40)
    assert painting.shape == rgb.shape and painting.dtype == np.uint8
    grey = painting.mean(axis=2)
    dark = labels == 0
    # ink where the photo is darkest, more than where it is lightest
    assert grey[dark].mean() < grey[labels == 2].mean() - 30
