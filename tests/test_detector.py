"""Detector: decoding, thresholds and NMS against boxes worked out by hand; both backends agree."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from objsearch.detector import COCO_CLASSES, decode, letterbox, load_detector, nms

torch = pytest.importorskip("torch")

CUP, LAPTOP, PERSON = COCO_CLASSES.index("cup"), COCO_CLASSES.index("laptop"), COCO_CLASSES.index("person")

# candidates in model-input pixels (640 x 640): cx, cy, w, h, class, score
CANDIDATES = [
    (320, 320, 100, 100, CUP, 0.9),     # A: kept
    (330, 325, 100, 100, CUP, 0.8),     # B: IoU with A = 8550 / 11450 = 0.75 -> suppressed
    (100, 100, 50, 40, LAPTOP, 0.6),    # C: kept
    (500, 500, 30, 30, PERSON, 0.3),    # D: below the 0.5 threshold
    (320, 320, 100, 100, LAPTOP, 0.7),  # E: same box as A, other class -> kept (class-aware NMS)
]


def v8_tensor():
    out = torch.zeros(1, 84, len(CANDIDATES))
    for j, (cx, cy, w, h, c, s) in enumerate(CANDIDATES):
        out[0, :4, j] = torch.tensor([cx, cy, w, h], dtype=torch.float32)
        out[0, 4 + c, j] = s
    return out


def v5_tensor():
    out = torch.zeros(1, len(CANDIDATES), 85)
    for j, (cx, cy, w, h, c, s) in enumerate(CANDIDATES):
        out[0, j, :5] = torch.tensor([cx, cy, w, h, s], dtype=torch.float32)  # objectness s, class prob 1
        out[0, j, 5 + c] = 1.0
    return out


class FixedYolo(torch.nn.Module):
    """A real TorchScript/ONNX model whose output is a known YOLO tensor (and depends on the input graph)."""

    def __init__(self, out):
        super().__init__()
        self.register_buffer("out", out)

    def forward(self, x):
        return self.out + 0.0 * x.mean()


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    d = tmp_path_factory.mktemp("models")
    paths = {}
    for name, t in (("v8", v8_tensor()), ("v5", v5_tensor())):
        m = FixedYolo(t).eval()
        ts = d / f"{name}.torchscript"
        onnx = d / f"{name}.onnx"
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)  # torch 2.13 deprecates TorchScript; models still use it
            torch.jit.script(m).save(str(ts))
            torch.onnx.export(m, torch.zeros(1, 3, 640, 640), str(onnx), dynamo=False, input_names=["images"], output_names=["output0"])
        paths[name] = (ts, onnx)
    return paths


# expected, in the coordinates of a 640 x 480 image: letterbox scale 1, 80 px of padding on top
EXPECTED = [("cup", 0.9, (270, 190, 370, 290)), ("laptop", 0.7, (270, 190, 370, 290)), ("laptop", 0.6, (75, 0, 125, 40))]


def as_tuples(dets):
    return [(d.cls, round(d.score, 5), tuple(round(v, 3) for v in d.box)) for d in dets]


def test_letterbox_by_hand():
    img = np.zeros((480, 640, 3), np.uint8)
    boxed, lb = letterbox(img, 640)
    assert boxed.shape == (640, 640, 3) and lb.scale == 1.0 and (lb.pad_x, lb.pad_y) == (0, 80)
    assert (boxed[:80] == 114).all() and (boxed[80:560] == 0).all()


def test_decode_threshold_and_nms_by_hand():
    boxes, scores, ids = decode(v8_tensor().numpy(), 80, "auto", 0.5)
    assert len(boxes) == 4  # D is below the threshold
    keep = nms(boxes, scores, ids, 0.45)
    assert [(int(ids[k]), round(float(scores[k]), 5)) for k in keep] == [(CUP, 0.9), (LAPTOP, 0.7), (LAPTOP, 0.6)]
    keep_loose = nms(boxes, scores, ids, 0.8)  # IoU 0.75 < 0.8: B survives
    assert len(keep_loose) == 4
    b5, s5, i5 = decode(v5_tensor().numpy(), 80, "auto", 0.5)
    np.testing.assert_allclose(b5, boxes) and np.testing.assert_allclose(s5, scores)


@pytest.mark.parametrize("layout", ["v8", "v5"])
def test_both_backends_agree_with_the_hand_boxes(models, layout):
    img = np.zeros((480, 640, 3), np.uint8)
    ts, onnx = models[layout]
    expected = [(c, s, tuple(float(v) for v in b)) for c, s, b in EXPECTED]
    torch_dets = load_detector(ts, threshold=0.5).detect(img)
    cv_dets = load_detector(onnx, threshold=0.5).detect(img)
    assert as_tuples(torch_dets) == expected
    assert as_tuples(cv_dets) == expected


def test_detect_command(models, tmp_path):
    import cv2
    from click.testing import CliRunner

    from objsearch_cli.main import cli

    img = tmp_path / "frame.png"
    cv2.imwrite(str(img), np.zeros((480, 640, 3), np.uint8))
    r = CliRunner().invoke(cli, ["detect", str(img), "--model", str(models["v8"][1]), "--threshold", "0.65",
                                 "--plot", str(tmp_path / "plots")], catch_exceptions=False)
    assert r.exit_code == 0, r.stderr
    rec = json.loads(r.stdout)
    assert [d["class"] for d in rec["detections"]] == ["cup", "laptop"]
    assert (tmp_path / "plots" / "frame.png").exists()
    r = CliRunner().invoke(cli, ["detect", str(img), "--model", str(tmp_path / "missing.onnx")])
    assert r.exit_code == 1 and "model file not found" in r.stderr


def test_bad_model_files(tmp_path):
    from objsearch.errors import InputError

    (tmp_path / "junk.onnx").write_bytes(b"junk")
    (tmp_path / "junk.pt").write_bytes(b"junk")
    with pytest.raises(InputError, match="ONNX"):
        load_detector(tmp_path / "junk.onnx")
    with pytest.raises(InputError, match="TorchScript"):
        load_detector(tmp_path / "junk.pt")
    with pytest.raises(InputError, match="neither"):
        decode(np.zeros((1, 7, 9)), 80)


def test_simulator_uses_a_real_detector_on_given_images(models, tmp_path):
    import cv2

    from objsearch.profile import load_profile
    from objsearch.priors import load_priors
    from objsearch.simulation import ImageCamera, Placement, run_episode
    from objsearch.world import load_world

    from .conftest import EXAMPLE, PRIORS

    for d in ("cup", "bowl", "background"):
        (tmp_path / d).mkdir()
        cv2.imwrite(str(tmp_path / d / "view.png"), np.zeros((480, 640, 3), np.uint8))
    det = load_detector(models["v8"][1], threshold=0.05)
    world, priors = load_world(EXAMPLE), load_priors(PRIORS)
    profile = load_profile()
    config, robot = profile.config, profile.robot
    # the model reports a cup in every image: the first look "finds" it; it never reports a bowl
    cup = run_episode(world, priors, Placement("cup", 6.9, 0.85), config, profile.make_planner(), seed=0, robot=robot,
                      in_room=True, camera=ImageCamera.from_folder(det, tmp_path, "cup"))
    assert cup["found"] and cup["segments"] == 1
    config = __import__("dataclasses").replace(config, max_looks=6)
    bowl = run_episode(world, priors, Placement("bowl", 6.6, 1.2), config, profile.make_planner(), seed=0, robot=robot,
                       in_room=True, camera=ImageCamera.from_folder(det, tmp_path, "bowl"))
    assert not bowl["found"] and bowl["segments"] == 6


def test_threads_are_set_on_purpose_and_checked():
    import cv2

    from objsearch.detector import set_threads
    from objsearch.errors import InputError

    before = cv2.getNumThreads()
    try:
        set_threads("opencv", 1)
        assert cv2.getNumThreads() == 1
        set_threads("opencv", None)  # None leaves it alone
        assert cv2.getNumThreads() == 1
    finally:
        cv2.setNumThreads(before)
    with pytest.raises(InputError, match="threads"):
        set_threads("torch", 0)
