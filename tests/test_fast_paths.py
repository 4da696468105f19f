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
    for g, w in zip(got, want):  # the same bits: same values summed in the same order
        assert g.dtype == np.float64 and g.shape == w.shape
        np.testing.assert_array_equal(g, w)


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
        # row sums and counts do not depend on the chunk; the segment sums are a BLAS product,
        # whose order of additions OpenBLAS picks by matrix size (small-matrix kernels): equal to
        # round-off only (on the example house's stencil chunks 64 and 256 give the same bits)
        np.testing.assert_array_equal(p_sum, ref[0])
        np.testing.assert_array_equal(n, ref[1])
        np.testing.assert_allclose(seg_p, ref[2], rtol=1e-13, atol=0)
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


#: sha256 (first 16 hex digits) of build_probmap(...).values on the example house, computed before
#: issue #18's room-bounded probmap (1e787b6): the cached priors and the room's window give these bits
PINNED_ROOM_MAPS = {
    ("cup", "kitchen", "none"): "264fa2c0750d8c4c",
    ("cup", "dining_room", "none"): "43a20fbc5d19415a",
    ("book", "bedroom", "none"): "cf4ec22f39771a55",
    ("laptop", "playroom", "support"): "f100f07bed5020aa",
    ("remote", "living_room", "none"): "37159793932e316b",
    ("book", "exercise_room", "support"): "59d5f99b636d198c",
}


def test_a_room_probmap_is_the_whole_map_computation_bit_for_bit():
    import hashlib

    from objsearch.priors import load_priors
    from objsearch.probmap import build_probmap, room_probability
    from objsearch.world import load_world
    from tests.conftest import EXAMPLE, PRIORS

    world, priors = load_world(EXAMPLE), load_priors(PRIORS)
    whole = (slice(0, world.map.data.shape[0]), slice(0, world.map.data.shape[1]))
    cases = dict(PINNED_ROOM_MAPS)
    cases.update({("cup", r.id, cal): None for r in world.rooms for cal in ("none", "support")})
    for (target, room, cal), digest in cases.items():
        pm, _ = build_probmap(world, priors, target, room_id=room, calibration=cal)
        # the straightforward computation: eq. (2) over every cell of the map, priors asked afresh
        plain, _ = room_probability(world, load_priors(PRIORS), target, room, window=whole, calibration=cal)
        assert plain.any()
        np.testing.assert_array_equal(pm.values, plain)
        np.testing.assert_array_equal(room_probability(world, priors, target, room, calibration=cal)[0], plain)
        if digest is not None:
            assert hashlib.sha256(pm.values.tobytes()).hexdigest()[:16] == digest, (target, room, cal)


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
