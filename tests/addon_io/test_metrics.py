"""addon/io/metrics.py (SPEC 8's error and jitter measures) against independent NumPy computations
on known arrays: the exit-3 jitter gate and the stats rest on these figures."""

import math

import numpy as np

from addon.io import metrics


def known_frames(seed=0, size=(40, 50)):
    rng = np.random.default_rng(seed)
    h, w = size
    frames = [rng.uniform(0, 1, (h, w, 3)).astype(np.float32) for _ in range(4)]
    covered = rng.uniform(0, 1, (h, w)) > 0.2
    return frames, covered


def test_flicker_map_is_the_largest_channel_of_the_difference_of_differences():
    (image, previous, reference, previous_reference), covered = known_frames(1)
    got = metrics.flicker_map(image, previous, reference, previous_reference, covered)
    h, w, _ = image.shape
    expected = np.zeros((h, w))
    for y in range(h):
        for x in range(w):
            if covered[y, x]:
                expected[y, x] = max(abs((float(image[y, x, c]) - float(previous[y, x, c]))
                                         - (float(reference[y, x, c]) - float(previous_reference[y, x, c])))
                                     for c in range(3))
    assert np.array_equal(got, expected)


def test_flicker_stats_are_the_mean_99th_percentile_and_max_over_covered_pixels():
    # 1000 known values 0.001 .. 1.000 on covered pixels, big ones off them: p99 by the definition
    # (linear interpolation between the order statistics at rank 0.99 * (n - 1)).
    values = np.arange(1, 1001) / 1000.0
    rng = np.random.default_rng(2)
    flicker = np.full(2000, 50.0)
    place = rng.permutation(2000)[:1000]
    flicker[place] = rng.permutation(values)
    covered = np.zeros(2000, bool)
    covered[place] = True
    stats = metrics.flicker_stats(flicker.reshape(40, 50), covered.reshape(40, 50))
    ordered = np.sort(values)
    rank = 0.99 * (len(ordered) - 1)
    low = int(math.floor(rank))
    p99 = ordered[low] + (ordered[low + 1] - ordered[low]) * (rank - low)
    assert math.isclose(stats["flicker_p99"], p99, rel_tol=1e-12)
    assert math.isclose(stats["flicker_p99"], 0.99001, rel_tol=1e-12)
    assert math.isclose(stats["flicker_mean"], 0.5005, rel_tol=1e-12)
    assert stats["flicker_max"] == 1.0


def test_flicker_stats_of_nothing_covered_are_zero():
    stats = metrics.flicker_stats(np.ones((3, 3)), np.zeros((3, 3), bool))
    assert stats == {"flicker_mean": 0.0, "flicker_p99": 0.0, "flicker_max": 0.0}


def test_popping_map_is_the_jump_of_the_local_lighting_part():
    (image, unculled, previous, previous_unculled), covered = known_frames(3)
    got = metrics.popping_map(image, unculled, previous, previous_unculled, covered)
    part_now = image.astype(np.float64) - unculled
    part_before = previous.astype(np.float64) - previous_unculled
    expected = np.abs(part_now - part_before).max(axis=-1) * covered
    assert np.array_equal(got, expected)


def test_image_errors_match_their_definitions():
    (image, reference, _, _), covered = known_frames(4)
    threshold = 0.3
    got = metrics.image_errors(image, reference, covered, threshold)
    diff = image[covered].astype(np.float64) - reference[covered].astype(np.float64)
    e = np.abs(diff).max(axis=1)
    assert math.isclose(got["max_error"], e.max(), rel_tol=1e-12)
    assert math.isclose(got["mean_error"], e.mean(), rel_tol=1e-12)
    assert math.isclose(got["psnr_db"], -10 * math.log10((diff ** 2).mean()), rel_tol=1e-12)
    assert math.isclose(got["over_threshold"], (e > threshold).sum() / e.size, rel_tol=1e-12)
    assert math.isclose(got["over_8bit"], (e > 1 / 255).sum() / e.size, rel_tol=1e-12)


def test_image_errors_of_an_exact_image_and_of_nothing_covered():
    (image, _, _, _), covered = known_frames(5)
    exact = metrics.image_errors(image, image.copy(), covered, 0.1)
    assert exact["max_error"] == 0.0 and exact["psnr_db"] == math.inf and exact["over_8bit"] == 0.0
    empty = metrics.image_errors(image, image * 0, np.zeros(covered.shape, bool), 0.1)
    assert empty == {"max_error": 0.0, "mean_error": 0.0, "psnr_db": math.inf, "over_threshold": 0.0,
                     "over_8bit": 0.0}


def test_pixel_error_and_channel_max():
    (image, reference, _, _), _ = known_frames(6)
    expected = np.abs(image.astype(np.float64) - reference).max(axis=-1)
    assert np.array_equal(metrics.pixel_error(image, reference), expected)
    assert np.array_equal(metrics.pixel_error(image, reference, np.float32), expected.astype(np.float32))
    four = np.random.default_rng(7).uniform(size=(5, 6, 4))
    assert np.array_equal(metrics.channel_max(four), four.max(axis=-1))


def test_the_error_counts_are_strictly_over_their_limits():
    # Errors exactly at the threshold and at one 8-bit step count as within; just above, over.
    step = 1.0 / 255.0
    errors = np.array([0.0, 0.3, 0.3 + 1e-9, step, 1.0 / 256.0 + 1e-6, 1.5 * step, 2.5 * step, 0.9])
    image = np.zeros((1, len(errors), 3))
    image[0, :, 1] = errors
    got = metrics.image_errors(image, np.zeros_like(image), np.ones((1, len(errors)), bool), 0.3)
    assert got["over_threshold"] == 2 / len(errors)  # 0.3 + 1e-9 and 0.9
    assert got["over_8bit"] == 5 / len(errors)  # not 0, 1/255 itself, nor 1/256 + 1e-6 (below it)


def test_flip_mean_is_zero_for_equal_images_and_grows_with_the_difference():
    (image, _, _, _), _ = known_frames(8)
    assert metrics.flip_mean(image, image.copy()) == 0.0
    slightly, very = np.clip(image + 0.02, 0, 1), 1.0 - image
    assert 0.0 < metrics.flip_mean(slightly, image) < metrics.flip_mean(very, image)


def test_flip_mean_refuses_what_the_package_would_exit_on():
    (image, _, _, _), _ = known_frames(9)
    assert metrics.flip_mean(image, image[:-1]) is None  # shapes differ
    assert metrics.flip_mean(image[..., :2], image[..., :2]) is None  # not RGB
    assert metrics.flip_mean(image[:1], image[:1]) is None  # under 2 pixels high
    broken = image.copy()
    broken[0, 0, 0] = np.nan
    assert metrics.flip_mean(broken, image) is None
