"""holoscene.stereo.SGM: API, bad input, and recovery of known disparities on synthetic pairs."""
from __future__ import annotations

import cv2
import numpy as np
import pytest

import holoscene
from holoscene.stereo import SGM, SGMConfig


def texture(h: int, w: int, seed: int) -> np.ndarray:
    """Smooth random texture in [0, 255] (float), so linear interpolation is meaningful."""
    rng = np.random.default_rng(seed)
    t = rng.uniform(0, 255, size=(h, w)).astype(np.float32)
    t = cv2.GaussianBlur(t, (0, 0), 0.8)
    t = (t - t.min()) / (t.max() - t.min()) * 255
    return t


def sample(t: np.ndarray, xs: np.ndarray) -> np.ndarray:
    """t sampled at column coordinates xs (H, W), row by row, linear interpolation."""
    h, w = t.shape
    x0 = np.clip(np.floor(xs).astype(int), 0, w - 2)
    a = np.clip(xs - x0, 0, 1)
    rows = np.arange(h)[:, None]
    return t[rows, x0] * (1 - a) + t[rows, x0 + 1] * a


def to_u8(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(np.clip(np.rint(a), 0, 255).astype(np.uint8))


def pair_from_disparity(disp: np.ndarray, seed: int, pad: int = 64):
    """Left/right pair of a slanted or constant disparity field d(x) = disp (left-image columns, smooth)."""
    h, w = disp.shape
    t = texture(h, w + 2 * pad, seed)
    xl = np.arange(w, dtype=np.float64)[None, :].repeat(h, 0)
    left = sample(t, xl + pad)
    # right(xr) = left(xl) with xr = xl - d(xl): invert per row by interpolating xl(xr).
    right = np.empty_like(left)
    for y in range(h):
        xr_of_xl = xl[y] - disp[y]
        xl_of_xr = np.interp(np.arange(w), xr_of_xl, xl[y], left=np.nan, right=np.nan)
        # outside the mapped range: extrapolate with the border disparity
        lo, hi = np.isnan(xl_of_xr) & (np.arange(w) < w / 2), np.isnan(xl_of_xr) & (np.arange(w) >= w / 2)
        xl_of_xr[lo] = np.arange(w)[lo] + disp[y, 0]
        xl_of_xr[hi] = np.arange(w)[hi] + disp[y, -1]
        right[y] = sample(t[y : y + 1], (xl_of_xr + pad)[None, :])[0]
    return to_u8(left), to_u8(right)


def bad_rate(d: np.ndarray, gt: np.ndarray, mask: np.ndarray, thr: float = 1.0):
    valid = np.isfinite(d) & mask
    density = valid.sum() / mask.sum()
    bad = (np.abs(d[valid] - gt[valid]) > thr).mean()
    return density, bad


@pytest.fixture(autouse=True)
def restore_threads():
    n = holoscene.get_num_threads()
    yield
    holoscene.set_num_threads(n)


def test_defaults_and_config_roundtrip():
    cfg = SGMConfig()
    assert (cfg.max_disparity, cfg.min_disparity, cfg.paths, cfg.fill) == (128, 0, 8, False)
    m = SGM()
    assert m.config == cfg
    m2 = SGM(64, -8, 4, p1=5, p2=90, fill=True)
    assert m2.config == SGMConfig(max_disparity=64, min_disparity=-8, paths=4, p1=5, p2=90, fill=True)
    assert SGM.from_config(m2.config).config == m2.config
    assert SGMConfig.from_dict(m2.config.to_dict()) == m2.config
    with pytest.raises(ValueError, match="max_disp: unknown key"):
        SGMConfig.from_dict({"max_disp": 3})


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(max_disparity=0), "max_disparity: must be positive, got 0"),
        (dict(max_disparity=-5, min_disparity=-10), "max_disparity: must be positive, got -5"),
        (dict(max_disparity=32, min_disparity=32), "min_disparity: must be smaller than max_disparity 32, got 32"),
        (dict(paths=6), "paths: must be 4 or 8, got 6"),
        (dict(paths=8.0), "paths: expected an integer, got 8.0"),
        (dict(p1=0), "p1: must be at least 1, got 0"),
        (dict(p1=10, p2=10), "p2: must be larger than p1 10, got 10"),
        (dict(p2=5000), "p2: must be at most 4000, got 5000"),
        (dict(census_width=8), r"census_width: must be odd and in \[1, 15\], got 8"),
        (dict(census_width=9, census_height=9), r"census_width \* census_height - 1 must be in \[1, 64\]"),
        (dict(uniqueness=100), r"uniqueness: must be in \[0, 99\]"),
        (dict(median=4), "median: must be 0, 3 or 5, got 4"),
        (dict(speckle_size=-1), "speckle_size: must be >= 0, got -1"),
        (dict(p2_gamma=float("nan")), "p2_gamma: must be finite, got nan"),
        (dict(fill=1), "fill: expected true or false, got 1"),
        (dict(lr_support=9), r"lr_support: must be in \[0, 8\], got 9"),
    ],
)
def test_bad_parameters(kwargs, message):
    with pytest.raises(ValueError, match=message):
        SGM(**kwargs)


def test_bad_images():
    img = np.zeros((20, 40), np.uint8)
    m = SGM(16)
    cases = [
        (img.astype(np.float32), img, "left must have dtype uint8, got float32"),
        (img, img.astype(np.uint16), "right must have dtype uint8, got uint16"),
        (img[0], img[0], r"left must have shape \(H, W\) or \(H, W, 3\), got \(40,\)"),
        (np.zeros((20, 40, 4), np.uint8), np.zeros((20, 40, 4), np.uint8), r"got \(20, 40, 4\)"),
        (np.zeros((20, 80), np.uint8)[:, ::2], img, "left must be C-contiguous"),
        (img, np.zeros((20, 41), np.uint8), r"left and right must have the same shape, got \(20, 40\) and \(20, 41\)"),
        (img, np.zeros((20, 40, 3), np.uint8), "left and right must have the same shape"),
        (np.zeros((0, 40), np.uint8), np.zeros((0, 40), np.uint8), "left must not be empty"),
        ([[1, 2]], img, "left must be a numpy.ndarray, got list"),
    ]
    for left, right, message in cases:
        with pytest.raises(ValueError, match=message):
            m.compute(left, right)
    with pytest.raises(ValueError, match="max_disparity must be at most the image width 40, got 64"):
        SGM(64).compute(img, img)


@pytest.mark.parametrize(
    "dmin, dmax, d",
    [(0, 40, 9.0), (-16, 21, -5.0), (5, 30, 17.0), (0, 23, 0.0)],
)
def test_constant_disparity_recovered(dmin, dmax, d):
    h, w = 60, 160
    gt = np.full((h, w), d)
    left, right = pair_from_disparity(gt, seed=int(dmax * 7 + 3))
    out = SGM(dmax, dmin).compute(left, right)
    assert out.dtype == np.float32 and out.shape == (h, w)
    mask = np.zeros((h, w), bool)
    mask[4:-4, max(4, int(d) + 4, dmax) : w - 4 - max(0, -dmin)] = True
    density, bad = bad_rate(out, gt, mask)
    assert density > 0.95, density
    assert bad < 0.01, bad


def test_slanted_and_piecewise_disparity_recovered():
    h, w = 80, 200
    # slanted plane 6 + 0.08 x (subpixel everywhere), range [2, 30) (count 28: not a multiple of 16)
    xs = np.arange(w)[None, :].repeat(h, 0)
    gt = 6 + 0.08 * xs
    left, right = pair_from_disparity(gt, seed=5)
    out = SGM(30, 2).compute(left, right)
    mask = np.zeros((h, w), bool)
    mask[4:-4, 32:-4] = True
    density, bad = bad_rate(out, gt, mask)
    assert density > 0.95 and bad < 0.02, (density, bad)
    # subpixel refinement: mean error well below that of integer disparities (0.25 on this plane)
    assert np.nanmean(np.abs(out[mask] - gt[mask])) < 0.18

    # piecewise: a fronto-parallel square (d = 24) in front of a background (d = 8)
    t_bg, t_fg = texture(h, w + 64, 11), texture(h, w + 64, 12)
    gt = np.full((h, w), 8.0)
    y0, y1, x0, x1 = 20, 60, 90, 150
    gt[y0:y1, x0:x1] = 24.0
    cols = np.arange(w)
    left = t_bg[:, 32 : 32 + w].copy()
    left[y0:y1, x0:x1] = t_fg[y0:y1, 32 + x0 : 32 + x1]
    right = t_bg[:, 32 + 8 : 32 + 8 + w].copy()  # right(xr) = bg(xr + 8)
    right[y0:y1, x0 - 24 : x1 - 24] = t_fg[y0:y1, 32 + x0 : 32 + x1]
    left, right = to_u8(left), to_u8(right)
    del cols
    for paths in (4, 8):
        out = SGM(40, 0, paths).compute(left, right)
        mask = np.zeros((h, w), bool)
        mask[4:-4, 44:-4] = True
        mask[:, x1 : x1 + 16 + 4] = False  # background occluded by the square (16 px) and its edge
        mask[y0 - 3 : y0 + 3, :] = False  # edges: depth discontinuities
        mask[y1 - 3 : y1 + 3, :] = False
        mask[:, x0 - 3 : x0 + 3] = False
        density, bad = bad_rate(out, gt, mask)
        assert density > 0.9 and bad < 0.02, (paths, density, bad)


def test_colour_equals_grey():
    rng = np.random.default_rng(2)
    gt = np.full((50, 120), 7.0)
    left, right = pair_from_disparity(gt, seed=8)
    # colour images whose grey conversion is the given pair
    tint = rng.integers(-20, 20, size=(50, 120, 3))
    lc = to_u8(np.clip(left[..., None] + tint, 0, 255))
    rc = to_u8(np.clip(right[..., None] + tint[:, ::-1], 0, 255))
    m = SGM(32)
    a = m.compute(lc, rc)
    b = m.compute(cv2.cvtColor(lc, cv2.COLOR_RGB2GRAY), cv2.cvtColor(rc, cv2.COLOR_RGB2GRAY))
    np.testing.assert_array_equal(a, b)
    grey3 = m.compute(np.repeat(left[..., None], 3, 2), np.repeat(right[..., None], 3, 2))
    np.testing.assert_array_equal(grey3, m.compute(left, right))


def test_four_and_eight_paths_differ_and_both_work():
    h, w = 70, 160
    xs = np.arange(w)[None, :].repeat(h, 0)
    ys = np.arange(h)[:, None].repeat(w, 1)
    gt = 10 + 0.04 * xs + 0.05 * ys
    left, right = pair_from_disparity(gt, seed=21)
    d4, d8 = SGM(32, paths=4).compute(left, right), SGM(32, paths=8).compute(left, right)
    assert not np.array_equal(d4, d8, equal_nan=True)
    mask = np.zeros((h, w), bool)
    mask[4:-4, 36:-4] = True
    for d in (d4, d8):
        density, bad = bad_rate(d, gt, mask)
        assert density > 0.9 and bad < 0.02


def test_fill_gives_dense_output_and_keeps_valid_pixels():
    h, w = 60, 150
    gt = np.full((h, w), 12.0)
    gt[15:45, 60:110] = 26.0
    t_bg, t_fg = texture(h, w + 64, 3), texture(h, w + 64, 4)
    left = t_bg[:, 32 : 32 + w].copy()
    left[15:45, 60:110] = t_fg[15:45, 92:142]
    right = t_bg[:, 44 : 44 + w].copy()
    right[15:45, 34:84] = t_fg[15:45, 92:142]
    left, right = to_u8(left), to_u8(right)
    sparse = SGM(40).compute(left, right)
    dense = SGM(40, fill=True).compute(left, right)
    assert np.isnan(sparse).any()
    assert np.isfinite(dense).all()
    valid = np.isfinite(sparse)
    np.testing.assert_array_equal(dense[valid], sparse[valid])
    # the occluded background strip right of the square is filled with background, not foreground
    occl = np.zeros((h, w), bool)
    occl[20:40, 110:122] = True
    assert np.mean(np.abs(dense[occl] - 12.0) <= 1.0) > 0.9
    # an all-invalid result (no texture) is filled with min_disparity
    flat = np.full((20, 40), 128, np.uint8)
    out = SGM(16, -2, fill=True, uniqueness=50).compute(flat, flat)
    assert np.isfinite(out).all()


def test_threads_give_identical_results():
    gt = np.full((90, 170), 11.0)
    gt[30:70, 60:120] = 19.0
    left, right = pair_from_disparity(gt, seed=9)
    m = SGM(48, -3, fill=False)
    holoscene.set_num_threads(1)
    a = m.compute(left, right)
    holoscene.set_num_threads(2)
    b = m.compute(left, right)
    np.testing.assert_array_equal(a, b)
    holoscene.set_num_threads(2)
    c = SGM(48, -3, paths=4, fill=True).compute(left, right)
    holoscene.set_num_threads(1)
    d = SGM(48, -3, paths=4, fill=True).compute(left, right)
    np.testing.assert_array_equal(c, d)


def _neighbour_counts(checked: np.ndarray, value: np.ndarray) -> np.ndarray:
    """Per pixel: how many of its 8 neighbours are finite in ``checked`` within 1 px of ``value`` there."""
    h, w = checked.shape
    pad = np.pad(checked, 1, constant_values=np.nan)
    n = np.zeros((h, w), int)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            if dy or dx:
                q = pad[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w]
                with np.errstate(invalid="ignore"):
                    n += np.abs(q - value) <= 1.0
    return n


@pytest.mark.parametrize("support", [4, 7])
def test_neighbour_support_keeps_exactly_the_supported_weak_pixels(support):
    """lr_support against its rule computed here: a pixel rejected by the uniqueness check or 1 px over the
    left-right tolerance takes its disparity when >= support of its 8 neighbours passed and agree within 1 px."""
    h, w = 90, 220
    xs = np.arange(w)[None, :].repeat(h, 0)
    gt = 8 + 0.05 * xs + 3 * np.sin(np.arange(h)[:, None] / 9.0)  # slanted, curved: weak pixels occur
    left, right = pair_from_disparity(gt, seed=21)
    rng = np.random.default_rng(4)  # strong sensor noise: many pixels fail the checks narrowly
    left, right = (to_u8(im.astype(float) + rng.normal(0, 20, im.shape)) for im in (left, right))
    raw = dict(max_disparity=40, median=0, speckle_size=0)
    checked = SGM(**raw, lr_support=0).compute(left, right)
    candidates = SGM(**raw, lr_support=0, uniqueness=0, lr_max_diff=2).compute(left, right)
    weak = np.isnan(checked) & np.isfinite(candidates)
    keep = weak & (_neighbour_counts(checked, candidates) >= support)
    want = np.where(keep, candidates, checked)
    got = SGM(**raw, lr_support=support).compute(left, right)
    assert keep.sum() > 100, keep.sum()  # a real test: the support keeps pixels here
    np.testing.assert_array_equal(got, want)
    # with the default post-processing the kept pixels are as accurate as the checked ones
    before, after = SGM(40, lr_support=0).compute(left, right), SGM(40, lr_support=support).compute(left, right)
    mask = np.zeros((h, w), bool)
    mask[4:-4, 44:-4] = True
    (d0, bad0), (d1, bad1) = bad_rate(before, gt, mask), bad_rate(after, gt, mask)
    assert d1 > d0 and bad1 <= bad0 + 0.002, (d0, bad0, d1, bad1)


def test_middlebury_motorcycle_quality():
    """Real data: Middlebury 2014 motorcycle (scikit-image), GT invalid = inf."""
    skimage_data = pytest.importorskip("skimage.data")
    left, right, gt = skimage_data.stereo_motorcycle()
    valid = np.isfinite(gt)
    d = SGM(64).compute(left, right)
    v = valid & np.isfinite(d)
    assert v.sum() / valid.sum() > 0.8
    assert np.mean(np.abs(d[v] - gt[v]) > 2.0) < 0.06
    dense = SGM(64, fill=True).compute(left, right)
    assert np.isfinite(dense).all()
    assert np.mean(np.abs(dense[valid] - gt[valid]) > 2.0) < 0.12
