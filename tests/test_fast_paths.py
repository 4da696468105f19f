"""Fast paths against the plain ones they replace (issue #18): bit-packed line of sight against the
ring-by-ring mask, look() against its plain form, chunk sizes, the FFT dense scores against the
per-viewpoint stencil, the candidate pool against np.flatnonzero, windowed rooms against the whole
map, the padded scene against its cells."""

from __future__ import annotations

import numpy as np
import pytest

from objsearch.mapio import MapInfo
from objsearch.viewpoints import SearchSpace, _Candidates, score_dense, score_dense_viewpoints, score, dense_viewpoints
from objsearch.visibility import Scene, SensorModel, _pack, _unpack, look, visible_annulus, visible_mask


def random_space(seed, n=60, res=0.1, occlusion=True, yaw=0.0, sensor=None):
    rng = np.random.default_rng(seed)
    opaque = rng.random((n, n)) < 0.08
    opaque[20:22, 5:40] = True  # a wall
    searchable = ~opaque & (rng.random((n, n)) < 0.9)
    prob = rng.random((n, n)) ** 3 * searchable
    info = MapInfo(n, n, res, 0.0, 0.0, yaw)
    sensor = sensor or SensorModel(0.3, 1.6, 58.0, 8, occlusion)
    return SearchSpace(prob / prob.sum(), searchable, searchable.copy(), opaque, info, sensor)


@pytest.mark.parametrize("count", [1, 5, 64, 70, 130])
def test_packed_line_of_sight_equals_the_ring_by_ring_mask(count):
    sp = random_space(count)
    rows, cols = np.nonzero(sp.standable)
    pick = np.random.default_rng(0).choice(len(rows), count, replace=False)
    o = sp.scene.flat(rows[pick], cols[pick])
    want = visible_mask(sp.scene, sp.stencil, o)[:, sp.stencil.annulus]
    got = visible_annulus(sp.scene, sp.stencil, o)
    assert want.any() and not want.all()  # walls block some of it: the test can fail
    np.testing.assert_array_equal(got, want)


#: relative tolerance between sums of the same ~1,000 positive terms added in different orders
#: (the kernel's plain sums, numpy's pairwise sum, BLAS products): round-off is ~1e-14 there
LOOK_RTOL = 1e-12


def plain_look(scene, st, origins, occlusion, chunk=64):
    """look() as it was before its codes, packed words and float32 counts: float weights from
    the searchable cells times the ring-by-ring mask, the same chunks (so the same BLAS shapes)."""
    off = (st.dr * scene.width + st.dc)[st.annulus]
    out = []
    for s in range(0, len(origins), chunk):
        o = origins[s : s + chunk]
        cells = o[:, None] + off[None, :]
        w = scene.searchable[cells].astype(np.float64)
        if occlusion:
            w *= visible_mask(scene, st, o)[:, st.annulus]
        p = scene.prob[cells] * w
        out.append((p.sum(axis=1), w.sum(axis=1), p @ st.sectors, w @ st.sectors))
    return [np.concatenate(parts) for parts in zip(*out)]


@pytest.fixture(params=["kernel", "numpy"])
def look_path(request, monkeypatch):
    """look() through the compiled kernel (objsearch/native/look.c; skipped where it is not built)
    and through its numpy fallback: searches use whichever is there, so both must give the bits."""
    from objsearch import native

    if request.param == "numpy":
        monkeypatch.setenv("OBJSEARCH_NATIVE", "0")
    elif native.load("look") is None:
        pytest.skip("objsearch.native.look is not built")
    return request.param


@pytest.mark.parametrize("occlusion", [False, True])
@pytest.mark.parametrize("count", [1, 5, 8, 64, 130])
def test_look_equals_its_plain_form(occlusion, count, look_path):
    sp = random_space(10 + count, occlusion=occlusion)
    rows, cols = np.nonzero(sp.standable)
    pick = np.random.default_rng(count).choice(len(rows), count, replace=False)
    o = sp.scene.flat(rows[pick], cols[pick])
    want = plain_look(sp.scene, sp.stencil, o, occlusion)
    got = look(sp.scene, sp.stencil, o, occlusion)
    if occlusion:  # walls hide cells the annulus holds: the visibility is exercised
        assert (want[1] < plain_look(sp.scene, sp.stencil, o, False)[1]).any()
    for g, w in zip(got, want):
        assert g.dtype == np.float64 and g.shape == w.shape
    # counts are integers: exact; sums of the same values in another order: to round-off
    np.testing.assert_array_equal(got[1], want[1])
    np.testing.assert_array_equal(got[3], want[3])
    np.testing.assert_allclose(got[0], want[0], rtol=LOOK_RTOL, atol=0)
    np.testing.assert_allclose(got[2], want[2], rtol=LOOK_RTOL, atol=0)


def test_bit_packing_puts_row_j_in_bit_j():
    rng = np.random.default_rng(2)
    for B in (1, 9, 64):
        rows = (rng.random((B, 37)) < 0.5).astype(np.uint8)
        words = _pack(rows)
        assert words.dtype == np.uint64 and words.shape == (37,)
        for j in range(64):
            np.testing.assert_array_equal((words >> np.uint64(j)) & np.uint64(1), rows[j] if j < B else 0)
        np.testing.assert_array_equal(_unpack(words, B), rows)


def test_scene_pads_and_codes_cells():
    prob = np.array([[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]])
    searchable = np.array([[True, False, True], [True, True, False]])
    opaque = np.array([[False, True, False], [False, False, True]])
    sc = Scene.build(prob, searchable, opaque, 1, (5, 7))  # a border of 2 cells
    assert sc.width == 7 and sc.pad == 2
    grid = sc.prob.reshape(6, 7)
    np.testing.assert_array_equal(grid[2:4, 2:5], [[0.1, 0.0, 0.3], [0.4, 0.5, 0.0]])  # prob · R(r)
    assert grid.sum() == pytest.approx(1.3)  # nothing in the border
    np.testing.assert_array_equal(sc.prob_window(), grid[2:4, 2:5])
    assert sc.opaque.reshape(6, 7)[[0, 1, 4, 5]].all() and sc.opaque.reshape(6, 7)[:, [0, 1, 5, 6]].all()
    assert not sc.searchable.reshape(6, 7)[[0, 1, 4, 5]].any()
    codes = sc.codes().reshape(6, 7)
    np.testing.assert_array_equal(codes[2:4, 2:5], [[1, 2, 1], [1, 1, 2]])
    assert (codes[0] == 2).all()
    assert sc.flat(5, 7) == 2 * 7 + 2 and sc.unflat(sc.flat(6, 9)) == (6, 9)
    other = sc.with_prob(prob[::-1])
    np.testing.assert_array_equal(other.prob.reshape(6, 7)[2:4, 2:5], prob[::-1])  # padded as given
    assert other.codes() is sc.codes() and other.opaque is sc.opaque


@pytest.mark.parametrize("occlusion", [False, True])
def test_look_is_the_same_whatever_the_chunk(occlusion, look_path):
    sp = random_space(3, occlusion=occlusion)
    rows, cols = np.nonzero(sp.standable)
    o = sp.scene.flat(rows, cols)
    ref = look(sp.scene, sp.stencil, o, occlusion, chunk=len(o))
    for chunk in (1, 7, 64, 256):
        p_sum, n, seg_p, seg_n = look(sp.scene, sp.stencil, o, occlusion, chunk=chunk)
        # counts do not depend on the chunk; the sums are equal to round-off (the segment sums
        # are a BLAS product, whose order of additions OpenBLAS picks by matrix size)
        np.testing.assert_allclose(p_sum, ref[0], rtol=LOOK_RTOL, atol=0)
        np.testing.assert_array_equal(n, ref[1])
        np.testing.assert_allclose(seg_p, ref[2], rtol=LOOK_RTOL, atol=0)
        np.testing.assert_array_equal(seg_n, ref[3])


@pytest.mark.parametrize("yaw", [0.0, 0.4])
def test_fft_dense_scores_equal_the_stencil(yaw):
    sp = random_space(7, occlusion=False, yaw=yaw)
    rc_f, pv_f, ps_f = score_dense(sp, "fft")
    rc_s, pv_s, ps_s = score_dense(sp, "stencil")
    np.testing.assert_array_equal(rc_f, rc_s)
    np.testing.assert_allclose(pv_f, pv_s, rtol=1e-9, atol=1e-14 * pv_s.max())
    np.testing.assert_allclose(ps_f, ps_s, rtol=1e-9, atol=1e-14 * ps_s.max())
    fast = score_dense_viewpoints(sp)
    slow = score(sp, dense_viewpoints(sp))
    assert [(v.cells, [s.cells for s in v.segments]) for v in fast] == [(v.cells, [s.cells for s in v.segments]) for v in slow]
    assert [v.p for v in fast] == pytest.approx([v.p for v in slow], rel=1e-9, abs=1e-14)


def test_fft_refuses_occlusion():
    from objsearch.errors import InputError

    with pytest.raises(InputError, match="line of sight"):
        score_dense(random_space(1, occlusion=True), "fft")
    # auto falls back to the stencil with occlusion
    rc, pv, _ = score_dense(random_space(1, occlusion=True))
    assert len(rc) == len(pv) > 0


def test_candidate_pool_draws_what_flatnonzero_draws():
    rng = np.random.default_rng(5)
    grid = rng.random((97, 131)) < 0.3
    pool = _Candidates(grid)
    plain = grid.copy()
    disk = np.ones((9, 9), bool)
    while pool.size:
        idx = np.flatnonzero(plain)
        assert pool.size == idx.size
        k = int(rng.integers(idx.size))
        pick = pool.nth(k)
        assert pick == idx[k]
        r, c = divmod(pick, grid.shape[1])
        r0, r1, c0, c1 = max(r - 4, 0), min(r + 5, 97), max(c - 4, 0), min(c + 5, 131)
        m = disk[r0 - r + 4 : r1 - r + 4, c0 - c + 4 : c1 - c + 4]
        plain[r0:r1, c0:c1] &= ~m
        pool.remove(r0, r1, c0, c1, m)
    assert not plain.any()


def test_room_window_changes_no_value():
    from objsearch.priors import load_priors
    from objsearch.probmap import build_probmap, room_probability
    from objsearch.viewpoints import search_space
    from objsearch.world import load_world
    from tests.conftest import EXAMPLE, PRIORS

    world, priors = load_world(EXAMPLE), load_priors(PRIORS)
    for room in ("kitchen", "bedroom"):
        whole, _ = room_probability(world, priors, "cup", room)
        win = world.room_box(room, 3)
        part, _ = room_probability(world, priors, "cup", room, window=win)
        assert whole[win].sum() == pytest.approx(1.0)
        np.testing.assert_array_equal(part, whole[win])
        outside = whole.copy()
        outside[win] = 0.0
        assert not outside.any()  # the window holds the whole room
        full_space = SearchSpace(whole * world.searchable(room), world.searchable(room),
                                 world.room_mask(room) & world.passable(0.18), world.opaque, world.map.info, SensorModel())
        cut = search_space(world, whole, room, SensorModel())
        assert cut.prob.size < full_space.prob.size / 3
        vps = dense_viewpoints(cut)
        assert [(v.row, v.col) for v in vps] == [(v.row, v.col) for v in dense_viewpoints(full_space)]
        a, b = score(cut, vps[::25]), score(full_space, vps[::25])
        assert a == b
    house, _ = build_probmap(world, priors, "cup", all_rooms=True)
    assert house.values.sum() == pytest.approx(1.0)


def test_help_loads_click_only_and_blas_is_single_threaded():
    import subprocess
    import sys

    code = ("import os, sys; from objsearch_cli.main import cli; "
            "heavy = sorted({m.split('.')[0] for m in sys.modules} & {'numpy', 'scipy', 'matplotlib', 'yaml', 'cv2'}); "
            "print(heavy, os.environ['OPENBLAS_NUM_THREADS'])")
    env = {k: v for k, v in __import__("os").environ.items() if k != "OPENBLAS_NUM_THREADS"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env).stdout
    assert out.split() == ["[]", "1"]


#: relative tolerance of a probability map against the same formula computed another way: the
#: blur is one Gaussian filter (~50 weighted terms per axis) and one renormalisation, so two
#: orders of additions differ by ~1e-15 relative; 1e-12 leaves room and still catches any real change
PROBMAP_RTOL = 1e-12


def plain_room_map(world, priors, target, room, sigma_m=0.3):
    """Eq. (2) straight from METHOD.md over the whole map, apart from objsearch.probmap: f(o_s, P) =
    g(o_s, P) p(o_s); p = Σ_s f p(o_τ | o_s) where Σ_s f > 0, p(o_τ | r*) elsewhere in the room;
    normalised over the room; the objects' part blurred (scipy, the whole map, zeros outside the
    room), cut to the room and renormalised to its share; the background left flat."""
    from scipy.ndimage import gaussian_filter

    support = world.searchable(room)
    room_prior = priors.object_room(target, world.room(room).type).probability
    f_sum, weighted = np.zeros(support.shape), np.zeros(support.shape)
    for obj, fp in zip(world.objects, world.object_footprints):
        e = priors.object_object(target, obj.cls)
        if e is None or not fp.mask.any():
            continue
        f = np.zeros(support.shape)
        f[fp.window] = fp.mask * obj.confidence
        f_sum += f
        weighted += f * e.probability
    raw = np.where(f_sum > 0, weighted, room_prior) * support
    raw /= raw.sum()
    on = f_sum > 0
    blurred = gaussian_filter(np.where(on, raw, 0.0), sigma_m / world.map.info.resolution, mode="constant") * support
    return np.where(on, 0.0, raw) + blurred * (np.where(on, raw, 0.0).sum() / blurred.sum())


def test_a_room_probmap_is_the_whole_map_computation():
    """build_probmap's room-bounded map (issue #18) against eq. (2) over every cell of the map:
    the same values to round-off, 0 outside the room, summing to 1."""
    from objsearch.priors import load_priors
    from objsearch.probmap import build_probmap, room_probability
    from objsearch.world import load_world
    from tests.conftest import EXAMPLE, PRIORS

    world, priors = load_world(EXAMPLE), load_priors(PRIORS)
    whole = (slice(0, world.map.data.shape[0]), slice(0, world.map.data.shape[1]))
    for target, room in [("cup", "kitchen"), ("cup", "dining_room"), ("book", "bedroom"),
                         ("remote", "living_room")] + [("cup", r.id) for r in world.rooms]:
        pm, _ = build_probmap(world, priors, target, room_id=room)
        want = plain_room_map(world, load_priors(PRIORS), target, room)
        assert want.any() and pm.values.sum() == pytest.approx(1.0, rel=1e-12)
        np.testing.assert_allclose(pm.values, want, rtol=PROBMAP_RTOL, atol=PROBMAP_RTOL * want.max())
        assert not pm.values[~world.searchable(room)].any()
    # calibration "support" has no second formula here: the room's window against the whole map
    for target, room, cal in [("laptop", "playroom", "support"), ("book", "exercise_room", "support")] + \
                             [("cup", r.id, cal) for r in world.rooms for cal in ("none", "support")]:
        pm, _ = build_probmap(world, priors, target, room_id=room, calibration=cal)
        plain, _ = room_probability(world, load_priors(PRIORS), target, room, window=whole, calibration=cal)
        assert plain.any()
        np.testing.assert_allclose(pm.values, plain, rtol=PROBMAP_RTOL, atol=PROBMAP_RTOL * plain.max())
        np.testing.assert_allclose(room_probability(world, priors, target, room, calibration=cal)[0], plain,
                                   rtol=PROBMAP_RTOL, atol=PROBMAP_RTOL * plain.max())


def test_a_room_probmap_on_a_tiled_house_costs_the_room(tmp_path, monkeypatch):
    """Issue #18: on the house tiled 2 x 2 (4x the cells, 4x the rooms and objects) one room's
    probmap considers the same objects, computes no room mixture again and allocates no more than
    on the house itself; the map it returns holds the house's values in tile (0, 0)."""
    import sys
    import tracemalloc

    from objsearch import probmap
    from objsearch.priors import Priors, load_priors
    from objsearch.world import load_world
    from tests.conftest import EXAMPLE, PRIORS, ROOT

    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        from _tiles import tile_world
    finally:
        sys.path.pop(0)
    worlds = {"house": load_world(EXAMPLE), "tiled": load_world(tile_world(2, tmp_path))}
    priors = load_priors(PRIORS)
    considered, mixtures = [], []
    weights, mix = probmap.object_weights, Priors._room_mixture
    monkeypatch.setattr(probmap, "object_weights", lambda *a: considered.append(len(a[4])) or weights(*a))
    monkeypatch.setattr(Priors, "_room_mixture", lambda self, *a: mixtures.append(a) or mix(self, *a))
    seen, maps = {}, {}
    for name, w in worlds.items():
        w.room_labels, w.object_mask  # once per world, as every search does
        probmap.build_probmap(w, priors, "cup", room_id="kitchen")
        considered.clear()
        mixtures.clear()
        tracemalloc.start()
        maps[name], _ = probmap.build_probmap(w, priors, "cup", room_id="kitchen")
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        seen[name] = (list(considered), len(mixtures), peak)
    H, W = worlds["house"].map.data.shape
    assert len(worlds["tiled"].rooms) == 4 * len(worlds["house"].rooms)
    np.testing.assert_array_equal(maps["tiled"].values[-H:, :W], maps["house"].values)
    assert not maps["tiled"].values[:-H].any() and not maps["tiled"].values[:, W:].any()
    assert seen["tiled"][:2] == seen["house"][:2] and seen["tiled"][1] == 0
    assert 0 < seen["house"][0][0] < len(worlds["house"].objects)
    # the old code's map-sized np.zeros alone was 8 MB here, 2 MB on the house
    assert seen["tiled"][2] < 1.5 * seen["house"][2] + 100_000
    assert seen["tiled"][2] < worlds["tiled"].map.data.size * 8 / 8
