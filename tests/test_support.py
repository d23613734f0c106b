"""Verification (`symlib.support`): support, significance against chance, parts, mass."""

import numpy as np
import pytest

from symlib.regions import largest_region, largest_regions, region_graph
from symlib.shapes import add_noise, glyph_points, normalize
from symlib.support import mirror_support, verify_planes


def test_verify_planes_keeps_supported_planes_with_lazy_densities(letter, candidates):
    _, norm = normalize(letter)
    normals, offsets = candidates(letter, 10, seed=3)
    called = []

    def density(indices):
        called.append(list(indices))
        return [0.5] * len(indices)

    syms = verify_planes(letter, norm, list(zip(normals, offsets, strict=True)), density, 0.02,
                         0.4)
    assert len(syms) == 1 and len(called) == 1 and len(called[0]) >= 1
    s = syms[0]
    assert abs(s.normal[0]) > 0.999 and s.density == 0.5
    support = mirror_support(letter, s.normal, s.offset, 0.02)
    np.testing.assert_array_equal(s.support_mask, support)
    # the region is grown on the region graph: the A's counter is linked to its outline
    assert s.strength == pytest.approx(largest_regions(support[None], region_graph(letter)).mean())
    assert s.strength > largest_region(letter, support).mean() + 0.2


def test_verify_planes_keeps_what_beats_chance_and_scores_by_it(letter):
    _, norm = normalize(letter)
    axis = [(np.array([1.0, 0.0]), 0.0)]
    strength = verify_planes(letter, norm, axis, [1.0], 0.02, chance=0.0)[0].strength
    # kept while its region holds 10% of what chance leaves beyond it, scored by that share
    chance = (strength - 0.1) / 0.9 - 0.01
    kept = verify_planes(letter, norm, axis, [1.0], 0.02, chance=chance)
    assert kept and kept[0].score == pytest.approx((strength - chance) / (1 - chance))
    assert not verify_planes(letter, norm, axis, [1.0], 0.02, chance=chance + 0.02)
    # the paper's absolute threshold on M(R) = |R| / |S|, on top of chance
    assert verify_planes(letter, norm, axis, [1.0], 0.02, strength - 0.01, chance=0.0)
    assert not verify_planes(letter, norm, axis, [1.0], 0.02, strength + 0.01, chance=0.0)


def test_a_letter_and_its_counter_hold_one_region():
    # a clean O: the outline alone holds 56% of the points, below what chance reaches on it
    # (53%, so 58% were needed); its two axes map the outline and the counter onto themselves
    points, norm = normalize(glyph_points("O", "DejaVu Serif", n=2000, seed=0))
    axes = [(np.array([1.0, 0.0]), 0.0), (np.array([0.0, 1.0]), 0.0)]
    kept = verify_planes(points, norm, axes, [1.0, 1.0], 0.016)
    assert len(kept) == 2
    assert all(s.strength > 0.99 for s in kept)


def test_particle_mass_is_the_share_of_particle_planes_near_each_plane():
    from symlib.planes import same_plane
    from symlib.support import particle_mass

    rng = np.random.default_rng(3)
    planes = rng.normal(size=(4, 2))
    planes /= np.linalg.norm(planes, axis=1, keepdims=True)
    offsets = rng.uniform(-0.5, 0.5, 4)
    # particles near the first two planes (some of them on the flipped orientation), the rest
    # anywhere
    near = rng.integers(0, 2, 60)
    t = np.radians(rng.normal(0, 3.0, 60))
    turn = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]]).transpose(2, 0, 1)
    p_normals = np.einsum("pij,pj->pi", turn, planes[near])
    p_offsets = offsets[near] + rng.normal(0, 0.03, 60)
    flip = rng.random(60) < 0.5
    p_normals[flip], p_offsets[flip] = -p_normals[flip], -p_offsets[flip]
    far = rng.normal(size=(40, 2))
    p_normals = np.vstack([p_normals, far / np.linalg.norm(far, axis=1, keepdims=True)])
    p_offsets = np.concatenate([p_offsets, rng.uniform(-1, 1, 40)])
    got = particle_mass(planes, offsets, p_normals, p_offsets)
    expected = [np.mean([same_plane((n, o), (pn, po), 5.0, 0.05)
                         for pn, po in zip(p_normals, p_offsets, strict=True)])
                for n, o in zip(planes, offsets, strict=True)]
    np.testing.assert_allclose(got, expected)
    assert got[0] > 0.1 and got[1] > 0.1
    assert particle_mass(planes, offsets, np.zeros((0, 2)), np.zeros(0)).tolist() == [0] * 4


def test_a_plane_few_particles_reached_needs_a_larger_region(letter):
    _, norm = normalize(letter)
    axis = [(np.array([1.0, 0.0]), 0.0)]
    plain = verify_planes(letter, norm, axis, [1.0], 0.02, chance=0.5)[0]
    assert np.isnan(plain.mass)

    def mass_of(share):
        return lambda normals, offsets: np.full(len(offsets), share)

    # at or above mass_full the score is the region's; below it, scaled by mass / mass_full
    full = verify_planes(letter, norm, axis, [1.0], 0.02, chance=0.5, mass=mass_of(0.04),
                         mass_full=0.03)[0]
    assert full.score == pytest.approx(plain.score) and full.mass == pytest.approx(0.04)
    half = verify_planes(letter, norm, axis, [1.0], 0.02, chance=0.5, mass=mass_of(0.015),
                         mass_full=0.03)[0]
    assert half.score == pytest.approx(plain.score / 2)
    # the scaled score must still reach the significance
    assert verify_planes(letter, norm, axis, [1.0], 0.02, chance=0.5, mass=mass_of(0.015),
                         mass_full=0.03, significance=0.99 * plain.score / 2)
    assert not verify_planes(letter, norm, axis, [1.0], 0.02, chance=0.5, mass=mass_of(0.015),
                             mass_full=0.03, significance=1.01 * plain.score / 2)
    with pytest.raises(ValueError, match="mass_full"):
        verify_planes(letter, norm, axis, [1.0], 0.02, chance=0.5, mass=mass_of(0.1),
                      mass_full=-1.0)
    # checked before anything is computed, with or without candidates
    with pytest.raises(ValueError, match="mass_full"):
        verify_planes(letter, norm, [], [], 0.02, chance=0.5, mass_full=2.0)


def test_a_parts_own_symmetry_is_judged_against_chance_on_that_part(two_letters):
    from dataclasses import replace

    from symlib.chance import Chance, chance_model
    from symlib.regions import shape_parts, spacing_graph
    from symlib.tolerance import default_eps

    # an H and a smaller T side by side: the T's axis holds about its share of the whole shape
    points, norm = two_letters
    labels, shares = shape_parts(points, spacing_graph(points))
    t_axis = [(np.array([1.0, 0.0]), float(points[900:, 0].mean()))]
    found = verify_planes(points, norm, t_axis, [1.0], 0.02, chance=0.0)
    strength = found[0].strength
    r = found[0].region_mask[900:].sum() / 500
    assert strength <= shares[1] and r > 0.5
    # the whole shape's chance above the T's region: only the part's test can keep it
    c_t = (r - 0.1) / 0.9 - 0.01
    chance = Chance(strength + 0.05, labels, shares, np.array([0.0, c_t]))
    kept = verify_planes(points, norm, t_axis, [1.0], 0.02, chance=chance)
    assert kept and kept[0].score == pytest.approx(shares[1] * (r - c_t) / (1 - c_t))
    assert not verify_planes(points, norm, t_axis, [1.0], 0.02,
                             chance=replace(chance, part_chances=np.array([0.0, c_t + 0.02])))
    assert not verify_planes(points, norm, t_axis, [1.0], 0.02, chance=strength + 0.05)
    # the paper's absolute threshold applies to both tests
    assert not verify_planes(points, norm, t_axis, [1.0], 0.02, strength + 0.01, chance=chance)
    # at 2% noise the tolerance covers much of the strokes and chance on the whole shape rises
    # above the T's region; judged on its part, the T's axis is still kept
    noisy, norm = normalize(add_noise(points, 0.02, seed=0))
    eps = default_eps(noisy)
    t_axis = [(np.array([1.0, 0.0]), float(noisy[900:, 0].mean()))]
    model = chance_model(noisy, eps)
    strength = verify_planes(noisy, norm, t_axis, [1.0], eps, chance=0.0)[0].strength
    assert model.share + 0.1 * (1 - model.share) > strength
    assert not verify_planes(noisy, norm, t_axis, [1.0], eps, chance=model.share)
    assert verify_planes(noisy, norm, t_axis, [1.0], eps)


def test_a_parts_plane_needs_the_particles_its_part_can_draw(two_letters):
    from symlib.chance import Chance
    from symlib.regions import shape_parts, spacing_graph

    # the T's axis passes the whole-shape test (chance 0); its part holds a share s of the
    # points and casts about s^2 of the votes, so mass_full s^2 of the particles weigh it fully
    # in the whole-shape test too (mass_full alone scaled it by mass / mass_full)
    points, norm = two_letters
    labels, shares = shape_parts(points, spacing_graph(points))
    t_axis = [(np.array([1.0, 0.0]), float(points[900:, 0].mean()))]
    chance = Chance(0.0, labels, shares, np.array([1.0, 1.0]))  # no part's test can pass
    plain = verify_planes(points, norm, t_axis, [1.0], 0.02, chance=chance)[0]
    s = shares[1]

    def mass_of(share):
        return lambda normals, offsets: np.full(len(offsets), share)

    full = verify_planes(points, norm, t_axis, [1.0], 0.02, chance=chance,
                         mass=mass_of(0.03 * s**2), mass_full=0.03)[0]
    assert full.score == pytest.approx(plain.score)
    half = verify_planes(points, norm, t_axis, [1.0], 0.02, chance=chance,
                         mass=mass_of(0.015 * s**2), mass_full=0.03)[0]
    assert half.score == pytest.approx(plain.score / 2)


def test_each_part_is_judged_on_its_own_largest_region(rectangle_and_square):
    from symlib.chance import Chance
    from symlib.regions import part_regions

    points, _, graph, labels, shares = rectangle_and_square
    square = labels == 1
    axis = [(np.array([1.0, 0.0]), 0.0)]
    _, norm = normalize(points)
    # the largest region is a stretch of a long edge of the rectangle; the square's own region
    # is all of it
    whole = verify_planes(points, norm, axis, [1.0], 0.02, chance=0.0)[0]
    assert whole.region_mask.sum() > square.sum() and not whole.region_mask[square].any()
    largest, regions = part_regions(whole.support_mask[None], graph, labels, 2)
    np.testing.assert_array_equal(largest[0], whole.region_mask)
    assert regions.shape == (2, 1, len(points))
    np.testing.assert_array_equal(regions[1, 0], square)
    assert not regions[0, 0, square].any() and regions[0, 0].sum() == whole.region_mask.sum()
    # chance dismisses the edge stretch on the rectangle and the whole shape; the square's
    # test keeps the axis with the square as its region
    chance = Chance(0.5, labels, shares, np.array([0.9, 0.2]))
    kept = verify_planes(points, norm, axis, [1.0], 0.02, chance=chance)
    assert len(kept) == 1
    np.testing.assert_array_equal(kept[0].region_mask, square)
    assert kept[0].score == pytest.approx(shares[1] * (1.0 - 0.2) / 0.8)


def test_verify_planes_rejects_an_unknown_refit(letter):
    with pytest.raises(ValueError, match="refit"):
        verify_planes(letter, None, [(np.array([1.0, 0.0]), 0.0)], [1.0], 0.02, refit="icp")


def test_a_tolerance_set_by_the_noise_switches_the_refit(letter, candidates):
    # where eps is at least NOISY_REFIT's factor times the clean floor, the default refit is the
    # tangent one with its repeats; below it, the pairs' refit of REFIT
    from symlib.refit import NOISY_REFIT
    from symlib.tolerance import EPS_FLOOR

    factor, refit, repeats = NOISY_REFIT[2]
    noisy = add_noise(letter, 0.02, seed=1)
    _, norm = normalize(noisy)
    cands = list(zip(*candidates(noisy, 10, seed=3), strict=True))

    def planes(eps, **kw):
        found = verify_planes(noisy, norm, cands, [1.0] * len(cands), eps, chance=0.0, **kw)
        return np.array([[*s.normal, s.offset] for s in found])

    high, low = 1.05 * factor * EPS_FLOOR[2], 0.95 * factor * EPS_FLOOR[2]
    np.testing.assert_array_equal(planes(high), planes(high, refit=refit, refine_repeats=repeats))
    np.testing.assert_array_equal(planes(low), planes(low, refit="pairs", refine_repeats=0))
    pairs = planes(high, refit="pairs", refine_repeats=0)
    assert pairs.shape != planes(high).shape or not np.allclose(pairs, planes(high))


def test_candidates_refined_in_groups_give_what_one_group_gives(two_letters, monkeypatch):
    # the groups run in threads; each candidate is refined on its own, so the split changes
    # nothing: the same planes, scores and supports (exactly), on a shape of two parts
    import symlib.support as S

    points, norm = two_letters
    rng = np.random.default_rng(5)
    cands = []
    for centre in np.repeat([points[:900, 0].mean(), points[900:, 0].mean()], 6):
        angle = rng.normal(0.0, 0.05)  # near the H's axis or the T's, to refit and judge
        cands.append((np.array([np.cos(angle), np.sin(angle)]), centre + rng.normal(0, 0.02)))
    calls = []
    group = S._refine_group
    monkeypatch.setattr(S, "_refine_group", lambda pts, c, *a: calls.append(len(c))
                        or group(pts, c, *a))
    split = verify_planes(points, norm, cands, [1.0] * len(cands), 0.02)
    assert calls == [6, 6]
    monkeypatch.setattr(S, "REFINE_GROUPS", 1)
    whole = verify_planes(points, norm, cands, [1.0] * len(cands), 0.02)
    assert calls[2:] == [12] and len(split) == len(whole) >= 2
    for a, b in zip(split, whole, strict=True):
        np.testing.assert_array_equal(a.normal, b.normal)
        assert (a.offset, a.score, a.strength) == (b.offset, b.score, b.strength)
        np.testing.assert_array_equal(a.support_mask, b.support_mask)


def test_prepared_points_are_smoothed_where_the_noise_sets_the_tolerance(letter):
    # supports and chance are measured on the same points: the smoothed outline of a noisy
    # letter, the letter itself when clean
    from symlib.chance import chance_model
    from symlib.smoothing import SMOOTH_FROM, verification_points
    from symlib.support import prepare_verification
    from symlib.tolerance import EPS_FLOOR, default_eps

    noisy, _ = normalize(add_noise(letter, 0.03, seed=0))
    eps = default_eps(noisy)
    assert eps >= SMOOTH_FROM[2] * EPS_FLOOR[2]
    prepared = prepare_verification(noisy, eps)
    np.testing.assert_array_equal(prepared.points, verification_points(noisy))
    assert np.abs(prepared.points - noisy).max() > 0.2 * eps
    assert prepared.chance.share == chance_model(prepared.points, eps).share
    clean = prepare_verification(letter, default_eps(letter))
    np.testing.assert_array_equal(clean.points, letter)
