"""The compiled look kernel (objsearch/native/look.c) against the numpy path it stands in for, the
plain-Python reference and sums worked out by hand, and its refusal of malformed calls.

What "equal" means here: counts are integers and must be exact; a masked value is p · m either
way, but the kernel sums plainly (a group's cells, then the groups) where numpy sums pairwise and
through a BLAS product (whose order depends on the CPU), so the sums are compared within
:data:`SUM_RTOL` relative: a few hundred to a few thousand additions of positive terms give
~1e-14 of round-off. tests/test_fast_paths.py runs its checks on both paths.
"""

from __future__ import annotations

import numpy as np
import pytest

from objsearch import native
from objsearch.mapio import MapInfo
from objsearch.viewpoints import SearchSpace, score_dense
from objsearch.visibility import SensorModel, _kernel_tables, look, look_numpy, reference_look, stencil
from tests.test_fast_paths import random_space

#: relative tolerance between the kernel's sums and numpy's (the same positive terms, added in
#: another order): round-off is ~1e-14 here, a wrong cell would be >= 1e-4 of a sum
SUM_RTOL = 1e-12

KERNEL = native.load("look")
pytestmark = pytest.mark.skipif(KERNEL is None, reason="objsearch.native.look is not built (no C compiler)")


def kernel_sums(space, origins, occlusion):
    return look(space.scene, space.stencil, origins, occlusion)


def assert_kernel_matches(got, want):
    p_sum, n, sp, sn = got
    np.testing.assert_array_equal(n, want[1])
    np.testing.assert_array_equal(sn, want[3])
    np.testing.assert_allclose(p_sum, want[0], rtol=SUM_RTOL, atol=0)
    np.testing.assert_allclose(sp, want[2], rtol=SUM_RTOL, atol=0)


def hand_space(n_rows=7, n_cols=7, opaque=None, prob=None, occlusion=True):
    """1 m cells, d_min 1 m, d_max 2 m, 4 segments of 90°: an annulus of 12 cells (ring 1 and the
    4 cells at 2 m; (±1, ±2) at 2.24 m and the corners are beyond d_max)."""
    opaque = np.zeros((n_rows, n_cols), bool) if opaque is None else opaque
    searchable = ~opaque
    prob = np.where(searchable, 0.01, 0.0) if prob is None else prob
    info = MapInfo(n_cols, n_rows, 1.0, 0.0, 0.0, 0.0)
    return SearchSpace(prob, searchable, searchable.copy(), opaque, info, SensorModel(1.0, 2.0, 90.0, 4, occlusion))


@pytest.mark.parametrize("occlusion", [False, True])
def test_a_wall_hides_the_cell_behind_it_by_hand(occlusion):
    opaque = np.zeros((7, 7), bool)
    opaque[3, 4] = True  # the viewpoint's east neighbour
    prob = np.where(~opaque, 0.01, 0.0)
    prob[3, 5] = 0.5  # two cells east: behind the wall (its parent is (3, 4))
    space = hand_space(opaque=opaque, prob=prob, occlusion=occlusion)
    o = space.scene.flat([3], [3])
    p_sum, n, sp, sn = kernel_sums(space, o, occlusion)
    # 12 annulus cells, the wall cell is not searchable; with occlusion (3, 5) is hidden too
    assert n[0] == (10 if occlusion else 11)
    assert p_sum[0] == pytest.approx(0.1 if occlusion else 0.6, rel=1e-15)
    # segment 0 faces east (bearings within ±45°): (2, 4) and (4, 4) on the diagonals, (3, 5)
    assert sn[0, 0] == (2 if occlusion else 3)
    assert sp[0, 0] == pytest.approx(0.02 if occlusion else 0.52, rel=1e-15)
    # the other three see 4 cells at 0.01 each: three of ring 1 (two diagonals) and the one at 2 m
    np.testing.assert_array_equal(sn[0, 1:], [4, 4, 4])
    np.testing.assert_allclose(sp[0, 1:], 0.04, rtol=1e-15)
    ref = reference_look(space.prob, space.searchable, space.opaque, 1.0, space.sensor, 3, 3)
    assert (n[0], list(sn[0])) == (ref[1], ref[3])
    assert_kernel_matches((p_sum, n, sp, sn), look_numpy(space.scene, space.stencil, o, occlusion))


@pytest.mark.parametrize("occlusion", [False, True])
def test_a_viewpoint_on_the_maps_border_sees_only_the_map(occlusion):
    space = hand_space(5, 7, occlusion=occlusion)
    o = space.scene.flat([0, 4, 2], [3, 0, 6])  # top edge, bottom-left corner, right edge
    p_sum, n, sp, sn = kernel_sums(space, o, occlusion)
    # top edge: ring 1 below and beside (5 cells) and (0, ±2), (2, 0) at 2 m; the corner: (0, 1),
    # (-1, 0), (-1, 1), (0, 2), (-2, 0); the right edge: 5 of ring 1, (0, -2), (±2, 0)
    np.testing.assert_array_equal(n, [8, 5, 8])
    np.testing.assert_allclose(p_sum, 0.01 * n, rtol=1e-14)
    for k, (r, c) in enumerate([(0, 3), (4, 0), (2, 6)]):
        ref = reference_look(space.prob, space.searchable, space.opaque, 1.0, space.sensor, r, c)
        assert (n[k], list(sn[k])) == (ref[1], ref[3])
        assert p_sum[k] == pytest.approx(ref[0], rel=1e-14)


@pytest.mark.parametrize("occlusion", [False, True])
@pytest.mark.parametrize("count", [1, 5, 64, 70, 130])
def test_kernel_sums_equal_the_numpy_path_and_the_reference(occlusion, count):
    space = random_space(40 + count, occlusion=occlusion)
    rows, cols = np.nonzero(space.standable)
    pick = np.random.default_rng(count).choice(len(rows), count, replace=False)
    o = space.scene.flat(rows[pick], cols[pick])
    got = kernel_sums(space, o, occlusion)
    want = look_numpy(space.scene, space.stencil, o, occlusion)
    if occlusion:  # the walls hide cells: line of sight is exercised
        assert (want[1] < look_numpy(space.scene, space.stencil, o, False)[1]).any()
    assert_kernel_matches(got, want)
    for k in range(min(count, 5)):
        p, n, sp, sn = reference_look(space.prob, space.searchable, space.opaque, space.info.resolution, space.sensor,
                                      rows[pick[k]], cols[pick[k]])
        assert (got[1][k], list(got[3][k])) == (n, sn)
        assert got[0][k] == pytest.approx(p, rel=1e-12)
        np.testing.assert_allclose(got[2][k], sp, rtol=1e-12)


@pytest.mark.parametrize("occlusion", [False, True])
@pytest.mark.parametrize("sensor", [(0.0, 1.2, 360.0, 1), (0.3, 1.6, 20.0, 13), (0.5, 2.5, 120.0, 5)],
                         ids=["dmin0-360deg", "gaps-between-segments", "wide-overlap"])
def test_kernel_sums_for_other_sensors(occlusion, sensor):
    space = random_space(77, occlusion=occlusion, sensor=SensorModel(*sensor, occlusion))
    o = space.scene.flat(*np.nonzero(space.standable))[::7]
    assert_kernel_matches(kernel_sums(space, o, occlusion), look_numpy(space.scene, space.stencil, o, occlusion))


def test_an_empty_annulus_takes_the_numpy_path():
    space = random_space(1, res=1.0, sensor=SensorModel(0.8, 0.9, 58.0, 8, True))  # no cell centre 0.8-0.9 m away
    assert len(space.stencil.annulus) == 0 and _kernel_tables(space.scene, space.stencil) is None
    p_sum, n, sp, sn = look(space.scene, space.stencil, space.scene.flat([5], [5]), True)
    assert p_sum.tolist() == n.tolist() == [0.0] and sp.shape == sn.shape == (1, 8) and not sp.any()


def test_kernel_sums_equal_the_numpy_path_on_the_example_house(house_space):
    rows, cols = np.nonzero(house_space.standable)
    o = house_space.scene.flat(rows[::97] + house_space.origin[0], cols[::97] + house_space.origin[1])
    want = look_numpy(house_space.scene, house_space.stencil, o, True)
    assert_kernel_matches(kernel_sums(house_space, o, True), want)
    r, c = rows[0], cols[0]
    p, n, sp, sn = reference_look(house_space.prob, house_space.searchable, house_space.opaque,
                                  house_space.info.resolution, house_space.sensor, r, c)
    assert (want[1][0], list(want[3][0])) == (n, sn) and want[0][0] == pytest.approx(p, rel=1e-12)


@pytest.fixture(scope="module")
def house_space():
    from objsearch.priors import load_priors
    from objsearch.probmap import build_probmap
    from objsearch.viewpoints import search_space
    from objsearch.world import load_world
    from tests.golden import ROOT

    world = load_world(ROOT / "examples/small_house/world.yaml")
    pm, _ = build_probmap(world, load_priors(ROOT / "priors/default.json"), "cup", all_rooms=True)
    return search_space(world, pm.values, None, SensorModel(occlusion=True))


def test_dense_scores_with_occlusion_equal_the_numpy_path(monkeypatch):
    space = random_space(5, occlusion=True)
    rc, pv, ps = score_dense(space)
    monkeypatch.setenv("OBJSEARCH_NATIVE", "0")
    rc_n, pv_n, ps_n = score_dense(space)
    np.testing.assert_array_equal(rc, rc_n)
    np.testing.assert_allclose(pv, pv_n, rtol=SUM_RTOL, atol=0)
    np.testing.assert_allclose(ps, ps_n, rtol=SUM_RTOL, atol=0)


def test_the_numpy_path_runs_where_the_kernel_is_off(monkeypatch):
    calls = []
    space = random_space(6, occlusion=True)
    o = space.scene.flat(*np.nonzero(space.standable))[:10]
    monkeypatch.setattr("objsearch.visibility.look_numpy", lambda *a, **k: calls.append(1) or look_numpy(*a, **k))
    look(space.scene, space.stencil, o, True)
    assert calls == []
    monkeypatch.setenv("OBJSEARCH_NATIVE", "0")
    look(space.scene, space.stencil, o, True)
    assert calls == [1]


@pytest.mark.parametrize("sensor", [SensorModel(), SensorModel(0.5, 3.0, 40.0, 13), SensorModel(0.0, 2.0, 360.0, 1),
                                    SensorModel(0.8, 3.5, 10.0, 360)], ids=["xtion", "13", "360deg", "360seg"])
def test_sector_groups_are_the_rows_of_sectors(sensor):
    st = stencil(0.05, sensor)
    sectors, order, starts = st.sector_bytes, st.group_order, st.group_starts
    rows, group = np.unique(st.sectors > 0, axis=0, return_inverse=True)  # the plain form
    np.testing.assert_array_equal(order, np.argsort(group.ravel(), kind="stable"))
    np.testing.assert_array_equal(np.diff(starts), np.bincount(group.ravel()))
    np.testing.assert_array_equal(sectors, st.sectors > 0)


def good_call(space, B=3):
    o = np.ascontiguousarray(space.scene.flat(*np.nonzero(space.standable))[:B], dtype=np.int64)
    Q = space.stencil.sectors.shape[1]
    args = [space.scene.codes(), space.scene.prob, *_kernel_tables(space.scene, space.stencil), o, True,
            np.empty(B), np.empty((B, Q)), np.empty(B), np.empty((B, Q))]
    return args


def test_good_call_works():
    space = random_space(8)
    args = good_call(space)
    KERNEL.look(*args)
    want = look_numpy(space.scene, space.stencil, args[8], True)
    np.testing.assert_array_equal(args[10], want[1])


@pytest.mark.parametrize("k, bad, error", [
    (0, lambda a: a.astype(np.float64), ValueError),  # codes: float64, not bytes
    (1, lambda a: a.astype(np.float32), ValueError),  # prob float32
    (1, lambda a: a[:-1].copy(), ValueError),  # prob shorter than codes
    (2, lambda a: a.astype(np.int32), ValueError),  # offsets int32
    (3, lambda a: a[::-1].copy(), ValueError),  # parents after their children
    (4, lambda a: a[::-1].copy(), ValueError),  # annulus places not increasing
    (5, lambda a: a[:-1].copy(), ValueError),  # sectors: not |A| x Q bytes
    (6, lambda a: np.zeros_like(a), ValueError),  # order: not a permutation
    (6, lambda a: a[::-1].copy(), ValueError),  # order: groups that mix rows of sectors
    (7, lambda a: a[:-1].copy(), ValueError),  # group_starts not ending at |A|
    (8, lambda a: a + 10**9, IndexError),  # an origin off the scene
    (8, lambda a: a - 10**9, IndexError),
    (8, lambda a: np.repeat(a, 2)[::2], ValueError),  # not contiguous
    (10, lambda a: a[:-1], ValueError),  # n too short
    (11, lambda a: a.astype(np.float32), ValueError),  # seg_n float32
    (12, lambda a: np.frombuffer(a.tobytes()), ValueError),  # p_sum read-only
])
def test_bad_calls_raise(k, bad, error):
    args = good_call(random_space(9))
    args[k] = bad(args[k])
    with pytest.raises(error):
        KERNEL.look(*args)


def test_outputs_must_be_given():
    args = good_call(random_space(9))
    args[12] = args[13] = None  # no sums
    with pytest.raises(TypeError):
        KERNEL.look(*args)
    with pytest.raises(TypeError):
        KERNEL.look(*args[:5])


def test_origins_at_the_very_edges_of_the_buffer():
    """The stencil spans offsets lo..hi (lo <= 0 <= hi) around an origin: every origin o with
    0 <= o + lo and o + hi <= L - 1 is inside the L cells, one cell further either way is not."""
    args = good_call(random_space(9))
    off = np.asarray(args[2])
    lo, hi, L = int(off.min()), int(off.max()), len(args[0])
    assert lo < 0 < hi
    for o, ok in ((-lo, True), (L - 1 - hi, True), (-lo - 1, False), (L - hi, False)):
        call = list(args)
        call[8] = np.array([o], dtype=np.int64)
        Q = args[11].shape[1]
        call[10:] = [np.empty(1), np.empty((1, Q)), np.empty(1), np.empty((1, Q))]
        if ok:
            KERNEL.look(*call)
        else:
            with pytest.raises(IndexError):
                KERNEL.look(*call)
