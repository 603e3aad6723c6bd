"""The C++ message product against a plain numpy implementation of its definition, the sampled product
against the exact one (moments of the pair particles), seeds and bad input."""
import numpy as np
import pytest

from holoscene import _core
from holoscene.context.nbp_reference import numpy_pair_weights

ctx = _core.context
POT = dict(lo_ab=np.array([-0.3, 0.1, -0.5, -0.5]), hi_ab=np.array([0.3, 0.3, 0.5, 0.5]),
           lo_ba=np.array([-0.3, -0.3, -0.5, -0.5]), hi_ba=np.array([0.3, -0.1, 0.5, 0.5]),
           relation_ab=np.array([0.05, 0.05, 0.6, 0.05, 0.25]), cooccurrence=0.9, volume_a=0.5, volume_b=0.5,
           outlier=0.05, box_lo=np.array([0.0, 0.0, -4.0, -4.0]), box_hi=np.array([1.0, 1.0, 0.0, 0.0]))
SIGMA = np.array([0.02, 0.02, 0.1, 0.1])


def states(rng, n, cv):
    return np.c_[0.5 + 0.15 * rng.standard_normal(n), cv + 0.05 * rng.standard_normal(n),
                 np.log(0.1) + 0.2 * rng.standard_normal((n, 2))]


def test_exact_product_equals_numpy_reference():
    rng = np.random.default_rng(2)
    xa, xb = states(rng, 40, 0.3), states(rng, 30, 0.5)
    wa, wb = rng.random(40), rng.random(30)
    r = ctx.pair_product(xa, wa, xb, wb, ctx.PairPotential(**POT), 10_000, 8, SIGMA, True, 1, 7)
    W = np.zeros((40, 30))
    W[r["index_a"], r["index_b"]] = r["weight"]
    ref = numpy_pair_weights(xa, wa, xb, wb, POT, 8, SIGMA, 7)
    assert np.abs(W - ref).max() <= 1e-5 * ref.max()  # float kernels in C++
    assert r["best"] == np.unravel_index(np.argmax(ref), ref.shape)
    # The product is selective: the learned offset puts b 0.1 .. 0.3 below a.
    assert np.sum(ref * (xb[None, :, 1] - xa[:, None, 1])) == pytest.approx(0.2, abs=0.05)


@pytest.mark.parametrize("na, nb, k, bounded", [(1, 17, 1, True), (33, 7, 5, False), (100, 100, 8, True),
                                                 (16, 50, 13, False)])
def test_exact_product_equals_numpy_on_ragged_sizes_and_zero_weights(na, nb, k, bounded):
    # Sizes off the 16-lane tiles, more votes than 8, zero weights on both sides (those pairs are dropped),
    # copies of a's boxes inside b (inside / around relations) and an unbounded state box.
    rng = np.random.default_rng(na * 1000 + nb)
    xa, xb = states(rng, na, 0.3), states(rng, nb, 0.5)
    grow = np.where(np.arange(nb // 3) % 2 == 0, 0.1, -0.1)[:, None] * [0.0, 0.0, 1.0, 0.5]
    xb[: nb // 3] = xa[rng.integers(na, size=nb // 3)] + grow
    wa, wb = rng.random(na), rng.random(nb)
    wa[rng.random(na) < 0.2] = 0.0
    wb[rng.random(nb) < 0.2] = 0.0
    wa[0] = wb[0] = 1.0  # something carries weight
    pot = dict(POT, relation_ab=np.array([0.3, 0.1, 0.3, 0.05, 0.25]))
    if not bounded:
        del pot["box_lo"], pot["box_hi"]
    r = ctx.pair_product(xa, wa, xb, wb, ctx.PairPotential(**pot), na * nb, k, SIGMA, True, 1, 3)
    assert len(r["weight"]) == np.count_nonzero(wa) * np.count_nonzero(wb)
    W = np.zeros((na, nb))
    W[r["index_a"], r["index_b"]] = r["weight"]
    ref = numpy_pair_weights(xa, wa, xb, wb, pot, k, SIGMA, 3)
    assert np.abs(W - ref).max() <= 1e-5 * ref.max()
    assert r["best"] == np.unravel_index(np.argmax(ref), ref.shape)


def test_sampled_product_moments_agree_with_exact():
    rng = np.random.default_rng(5)
    xa, xb = states(rng, 80, 0.3), states(rng, 80, 0.5)
    wa, wb = rng.random(80) + 0.1, rng.random(80) + 0.1
    pot = ctx.PairPotential(**POT)

    def moments(exact, seed):
        r = ctx.pair_product(xa, wa, xb, wb, pot, 3000, 8, SIGMA, exact, 30_000, seed)
        x = np.c_[xa[r["index_a"]], xb[r["index_b"]]]
        w = np.asarray(r["weight"])[:, None]
        mean = (w * x).sum(0) / w.sum()
        return mean, np.sqrt((w * (x - mean) ** 2).sum(0) / w.sum())

    (me, se), (ms, ss) = moments(True, 1), moments(False, 2)
    spread = np.tile([0.15, 0.05, 0.2, 0.2], 2)
    assert np.all(np.abs(ms - me) < spread / 4)
    assert np.all(np.abs(ss - se) < spread / 4)


def test_seeded_and_checked():
    rng = np.random.default_rng(3)
    xa, xb = states(rng, 50, 0.3), states(rng, 50, 0.5)
    w = np.ones(50)
    pot = ctx.PairPotential(**POT)
    a = ctx.pair_product(xa, w, xb, w, pot, 100, 8, SIGMA, False, 400, 11)
    b = ctx.pair_product(xa, w, xb, w, pot, 100, 8, SIGMA, False, 400, 11)
    c = ctx.pair_product(xa, w, xb, w, pot, 100, 8, SIGMA, False, 400, 12)
    assert np.array_equal(a["index_a"], b["index_a"]) and np.array_equal(a["index_b"], b["index_b"])
    assert not (np.array_equal(a["index_a"], c["index_a"]) and np.array_equal(a["index_b"], c["index_b"]))
    assert len(a["weight"]) == 100 and np.isfinite(a["weight"]).all()
    with pytest.raises(ValueError, match="xa must have shape"):
        ctx.pair_product(xa[:, :3].copy(), w, xb, w, pot, 100, 8, SIGMA, False, 400, 0)
    with pytest.raises(ValueError, match="wb must have shape"):
        ctx.pair_product(xa, w, xb, w[:5].copy(), pot, 100, 8, SIGMA, False, 400, 0)
    bad = w.copy()
    bad[0] = -1
    with pytest.raises(ValueError, match="wa must be finite and >= 0"):
        ctx.pair_product(xa, bad, xb, w, pot, 100, 8, SIGMA, False, 400, 0)
    with pytest.raises(ValueError, match="particles must be >= 1"):
        ctx.pair_product(xa, w, xb, w, pot, 0, 8, SIGMA, False, 400, 0)
    with pytest.raises(ValueError, match="cooccurrence"):
        ctx.PairPotential(**{**POT, "cooccurrence": 2.0})
    # Degenerate (zero) covariance: still finite weights (bandwidth floor).
    z = ctx.pair_product(xa, w, xb, w, pot, 100, 8, np.zeros(4), True, 1, 0)
    assert np.isfinite(z["weight"]).all() and abs(sum(z["weight"]) - 1) < 1e-9


def test_context_factor():
    rng = np.random.default_rng(4)
    sources = states(rng, 20, 0.3)        # class b, above
    near = sources[:5].copy()
    near[:, 1] += 0.2                      # where b predicts a (0.1 .. 0.3 below b)
    far = sources[:5].copy()
    far[:, 1] -= 0.25                      # above b: inconsistent
    pot = ctx.PairPotential(**{**POT, "lo_ab": POT["lo_ba"], "hi_ab": POT["hi_ba"], "lo_ba": POT["lo_ab"],
                                  "hi_ba": POT["hi_ab"], "relation_ab": np.array([0.05, 0.05, 0.05, 0.6, 0.25])})
    f_near = ctx.context_factor(near, sources, np.ones(20), pot, 8, SIGMA, 0)
    f_far = ctx.context_factor(far, sources, np.ones(20), pot, 8, SIGMA, 0)
    assert np.all(f_near > 1) and np.all(f_far < 1) and np.all(f_far > 0)
    assert np.all(ctx.context_factor(near, np.zeros((0, 4)), np.zeros(0), pot, 8, SIGMA, 0) == 1.0)


def test_unique_rows_equals_numpy_row_unique():
    """The duplicate merge's fast row unique (one mixed-radix key per row) gives numpy's row sort exactly:
    the same distinct rows in the same order and the same inverse, also when the keys would overflow."""
    from holoscene.context.nbp import _unique_rows

    rng = np.random.default_rng(7)
    cases = [rng.integers(0, rng.integers(1, 60), size=(rng.integers(1, 300), rng.integers(1, 8)))
             for _ in range(100)]
    cases += [np.zeros((0, 3), np.int64), rng.integers(0, 10**6, size=(50, 5)), np.full((20, 2), 3)]
    for rows in cases:
        u, inv = np.unique(rows, axis=0, return_inverse=True)
        u2, inv2 = _unique_rows(rows)
        assert np.array_equal(u, u2) and np.array_equal(inv.ravel(), inv2)
    assert len(_unique_rows(np.array([[1, 2], [1, 2], [0, 5]]))[0]) == 2  # not all rows distinct: a real merge
