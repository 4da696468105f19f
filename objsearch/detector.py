"""Object detectors for the looks of a search: YOLO-layout models as TorchScript (PyTorch) or ONNX
(OpenCV DNN), with decoding, thresholds, non-maximum suppression and COCO class names.

Both backends share the pre-processing (letterbox to the model's square input, RGB, 0..1, NCHW) and
the decoding, so they give the same detections for the same model (tests/test_detector.py).
Output layouts:

* YOLOv5: (1, N, 5 + C) rows ``cx, cy, w, h, objectness, class scores...``; score = obj · class;
* YOLOv8: (1, 4 + C, N) columns ``cx, cy, w, h, class scores...``; score = class score.

Boxes are in model-input pixels; they are mapped back to the image through the letterbox.
torch is optional (``pip install 'objsearch[detect]'``); the OpenCV backend needs only OpenCV.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import InputError, MissingFileError, ObjsearchError

#: the limits of docs/formats.md ("Limits") for a detector's input image, checked from the file's
#: size and its header before any pixel is decoded: a 50 MP frame is 150 MB as BGR, and a few
#: hundred bytes of PNG can announce 100,000 x 100,000 pixels (30 GB)
MAX_IMAGE_PIXELS = 50_000_000
MAX_IMAGE_BYTES = 256 * 2**20


def image_size(path) -> tuple[int, int]:
    """(width, height) [px] of an image file from its header (PIL: JPEG, PNG, BMP, TIFF, WebP,
    PPM...), no pixel decoded. Errors are one line naming the file: missing, a folder, over
    :data:`MAX_IMAGE_BYTES` or :data:`MAX_IMAGE_PIXELS`, or not an image."""
    from .fileio import check_file

    path = check_file(path, "image", MAX_IMAGE_BYTES, article="an")
    return _header_size(path, path)


def encoded_image_size(data: bytes, name: str) -> tuple[int, int]:
    """:func:`image_size` of an encoded image in memory (a camera frame's JPEG or PNG bytes);
    errors name it as ``name``."""
    import io

    if len(data) > MAX_IMAGE_BYTES:
        raise InputError(f"{name}: {len(data) / 2**20:.1f} MiB is above the {MAX_IMAGE_BYTES / 2**20:.0f} MiB "
                         "limit for an image (docs/formats.md, Limits)")
    return _header_size(io.BytesIO(data), name)


def _header_size(source, name) -> tuple[int, int]:
    import warnings

    from PIL import Image, UnidentifiedImageError

    over = f"is above the limit of {MAX_IMAGE_PIXELS:,} pixels for an image (docs/formats.md, Limits)"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", Image.DecompressionBombWarning)  # ours is the lower limit, checked below
        try:
            with Image.open(source) as im:  # reads the header only
                width, height = im.size
        except Image.DecompressionBombError:  # PIL's own limit, above ours
            raise InputError(f"{name}: {over}") from None
        except (UnidentifiedImageError, OSError, SyntaxError, ValueError):
            raise InputError(f"{name}: cannot read the image (not an image file, or its header is damaged)") from None
    if width * height > MAX_IMAGE_PIXELS:
        raise InputError(f"{name}: {width} x {height} pixels {over}")
    return width, height


def read_image(path) -> np.ndarray:
    """A detector's input image as BGR uint8 of shape (H, W, 3), its size checked first (:func:`image_size`)."""
    import cv2

    image_size(path)

    try:
        img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    except cv2.error:
        img = None
    if img is None:
        raise InputError(f"{path}: cannot read the image")
    return img


COCO_CLASSES = (
    "person", "bicycle", "car", "motorcycle", "airplane", "bus", "train", "truck", "boat", "traffic light",
    "fire hydrant", "stop sign", "parking meter", "bench", "bird", "cat", "dog", "horse", "sheep", "cow",
    "elephant", "bear", "zebra", "giraffe", "backpack", "umbrella", "handbag", "tie", "suitcase", "frisbee",
    "skis", "snowboard", "sports ball", "kite", "baseball bat", "baseball glove", "skateboard", "surfboard",
    "tennis racket", "bottle", "wine glass", "cup", "fork", "knife", "spoon", "bowl", "banana", "apple",
    "sandwich", "orange", "broccoli", "carrot", "hot dog", "pizza", "donut", "cake", "chair", "couch",
    "potted plant", "bed", "dining table", "toilet", "tv", "laptop", "mouse", "remote", "keyboard",
    "cell phone", "microwave", "oven", "toaster", "sink", "refrigerator", "book", "clock", "vase", "scissors",
    "teddy bear", "hair drier", "toothbrush",
)
LAYOUTS = ("auto", "v5", "v8")


class DetectorUnavailable(ObjsearchError, ImportError):
    """A backend's library is not installed."""


@dataclass(frozen=True)
class Detection:
    """One detection, from an in-process model or a detection topic: class name (objsearch
    vocabulary, or as the topic spelled it), score in [0, 1], box (x1, y1, x2, y2) in pixels (empty
    when a topic gives none), the model's class id (-1 when unknown)."""

    cls: str
    score: float
    box: tuple = ()
    class_id: int = -1

    def record(self) -> dict:
        return {"class": self.cls, "score": round(self.score, 6), "box": [round(v, 2) for v in self.box], "class_id": self.class_id}


@dataclass(frozen=True)
class Letterbox:
    """How an image was fitted into the square model input: scale, then padding [pixels]."""

    scale: float
    pad_x: float
    pad_y: float


def letterbox(image: np.ndarray, size: int) -> tuple[np.ndarray, Letterbox]:
    """Resize keeping the aspect ratio and pad to ``size`` × ``size`` with grey (114), YOLO's convention."""
    import cv2

    h, w = image.shape[:2]
    s = min(size / h, size / w)
    nh, nw = int(round(h * s)), int(round(w * s))
    resized = cv2.resize(image, (nw, nh), interpolation=cv2.INTER_LINEAR) if (nh, nw) != (h, w) else image
    px, py = (size - nw) / 2, (size - nh) / 2
    out = np.full((size, size, 3), 114, dtype=np.uint8)
    top, left = int(round(py - 0.1)), int(round(px - 0.1))
    out[top : top + nh, left : left + nw] = resized
    return out, Letterbox(s, left, top)


def to_blob(image: np.ndarray) -> np.ndarray:
    """BGR uint8 (H, W, 3) → RGB float32 (1, 3, H, W) in 0..1."""
    return np.ascontiguousarray(image[:, :, ::-1].transpose(2, 0, 1)[None].astype(np.float32) / 255.0)


def decode(output: np.ndarray, num_classes: int, layout: str = "auto", threshold: float = 0.5):
    """Candidate boxes of a YOLO output: (boxes x1y1x2y2 [input px], scores, class ids), before NMS."""
    out = np.asarray(output, dtype=np.float32)
    if out.ndim == 3:
        if out.shape[0] != 1:
            raise InputError(f"model output: batch of {out.shape[0]}; expected 1")
        out = out[0]
    if out.ndim != 2:
        raise InputError(f"model output: expected (1, N, 5+C) or (1, 4+C, N), got shape {tuple(output.shape)}")
    if layout == "auto":
        if out.shape[0] == 4 + num_classes and out.shape[1] != 4 + num_classes:
            layout = "v8"
        elif out.shape[1] == 5 + num_classes:
            layout = "v5"
        elif out.shape[1] == 4 + num_classes:
            layout = "v8"
            out = out.T  # already (N, 4 + C)
            return _decode_rows(out, "v8", threshold)
        else:
            raise InputError(f"model output of shape {tuple(output.shape)} fits neither YOLOv5 (N, {5 + num_classes}) "
                             f"nor YOLOv8 ({4 + num_classes}, N) for {num_classes} classes")
    if layout == "v8":
        if out.shape[0] != 4 + num_classes:
            raise InputError(f"model output: YOLOv8 layout needs {4 + num_classes} rows, got {out.shape[0]}")
        out = out.T
    elif out.shape[1] != 5 + num_classes:
        raise InputError(f"model output: YOLOv5 layout needs {5 + num_classes} columns, got {out.shape[1]}")
    return _decode_rows(out, layout, threshold)


def _decode_rows(rows, layout, threshold):
    if layout == "v5":
        cls_scores = rows[:, 5:] * rows[:, 4:5]
    else:
        cls_scores = rows[:, 4:]
    ids = cls_scores.argmax(axis=1)
    scores = cls_scores[np.arange(len(rows)), ids]
    keep = scores >= threshold
    cx, cy, w, h = (rows[keep, i] for i in range(4))
    boxes = np.column_stack([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2])
    return boxes, scores[keep], ids[keep]


def nms(boxes, scores, ids, iou_threshold=0.45, score_threshold=0.0):
    """Class-aware non-maximum suppression (OpenCV's ``NMSBoxesBatched``); indices, best first."""
    import cv2

    if len(boxes) == 0:
        return np.zeros(0, dtype=int)
    xywh = np.column_stack([boxes[:, 0], boxes[:, 1], boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1]])
    idx = cv2.dnn.NMSBoxesBatched(xywh.tolist(), scores.astype(float).tolist(), ids.astype(int).tolist(),
                                  float(score_threshold), float(iou_threshold))
    idx = np.asarray(idx, dtype=int).ravel()
    return idx[np.argsort(-scores[idx], kind="stable")]


class Detector:
    """Shared pre- and post-processing; backends implement :meth:`forward`."""

    def __init__(self, path, input_size=640, threshold=0.5, iou=0.45, layout="auto", class_names=COCO_CLASSES):
        if layout not in LAYOUTS:
            raise InputError(f"layout: expected one of {', '.join(LAYOUTS)}, got {layout!r}")
        if not 0 <= threshold <= 1:
            raise InputError(f"threshold: must lie in [0, 1], got {threshold}")
        self.path = Path(path)
        self.input_size = int(input_size)
        self.threshold, self.iou, self.layout = float(threshold), float(iou), layout
        self.class_names = tuple(class_names)
        self.timing = {"forward_s": 0.0, "post_s": 0.0, "frames": 0}

    def forward(self, blob: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def detect(self, image: np.ndarray) -> list[Detection]:
        """Detections in a BGR image (H, W, 3) uint8, boxes in its pixel coordinates, best first."""
        if image is None or image.ndim != 3 or image.shape[2] != 3:
            raise InputError("detect: expected a BGR image of shape (H, W, 3)")
        boxed, lb = letterbox(image, self.input_size)
        t0 = time.perf_counter()
        out = self.forward(to_blob(boxed))
        t1 = time.perf_counter()
        dets = self.postprocess(out, lb, image.shape[:2])
        self.timing["forward_s"] += t1 - t0
        self.timing["post_s"] += time.perf_counter() - t1
        self.timing["frames"] += 1
        return dets

    def postprocess(self, out, lb: Letterbox, shape) -> list[Detection]:
        boxes, scores, ids = decode(out, len(self.class_names), self.layout, self.threshold)
        keep = nms(boxes, scores, ids, self.iou)
        h, w = shape
        result = []
        for k in keep:
            x1, y1, x2, y2 = boxes[k]
            x1, x2 = [(v - lb.pad_x) / lb.scale for v in (x1, x2)]
            y1, y2 = [(v - lb.pad_y) / lb.scale for v in (y1, y2)]
            box = (float(np.clip(x1, 0, w)), float(np.clip(y1, 0, h)), float(np.clip(x2, 0, w)), float(np.clip(y2, 0, h)))
            cid = int(ids[k])
            name = self.class_names[cid] if cid < len(self.class_names) else str(cid)
            result.append(Detection(name, float(scores[k]), box, cid))
        return result


class TorchDetector(Detector):
    """A TorchScript model file (``torch.jit.load``), on the CPU or CUDA."""

    def __init__(self, path, device="cpu", **kw):
        super().__init__(path, **kw)
        try:
            import torch
        except ImportError:
            raise DetectorUnavailable(
                "the PyTorch backend needs torch: pip install 'objsearch[detect]' (torch==2.13.0 is the CPU build), "
                "or use an .onnx model with the OpenCV backend") from None
        if device == "cuda" and not torch.cuda.is_available():
            raise InputError("--device cuda: no CUDA device is available to torch")
        self.torch = torch
        self.device = torch.device(device)
        import warnings

        try:
            with warnings.catch_warnings():
                # torch 2.13 deprecates TorchScript, the format YOLO exports still ship in
                warnings.simplefilter("ignore", DeprecationWarning)
                self.model = torch.jit.load(str(path), map_location=self.device).eval()
        except Exception as exc:  # torch raises RuntimeError/ValueError variants for bad files
            raise InputError(f"{path}: not a TorchScript model ({type(exc).__name__})") from None

    def forward(self, blob):
        with self.torch.inference_mode():
            out = self.model(self.torch.from_numpy(blob).to(self.device))
        if isinstance(out, (tuple, list)):
            out = out[0]
        return out.detach().float().cpu().numpy()


class OpenCVDetector(Detector):
    """An ONNX model file run by OpenCV's DNN module (CPU)."""

    def __init__(self, path, **kw):
        super().__init__(path, **kw)
        import cv2

        try:
            self.net = cv2.dnn.readNetFromONNX(str(path))
        except cv2.error:
            raise InputError(f"{path}: OpenCV cannot read this ONNX model") from None

    def forward(self, blob):
        self.net.setInput(blob)
        return np.asarray(self.net.forward())


def set_threads(backend: str, threads: int | None) -> None:
    """CPU threads of a backend's forward pass (process-wide: torch.set_num_threads,
    cv2.setNumThreads); None leaves the library's default (one per core). On a robot's CPU that
    also runs navigation, 1 thread is the safe choice: two threads on two busy cores fell to
    1.9-2.5 fps where one gave 3.5x more (docs/performance.md, "Threads")."""
    if threads is None:
        return
    if not (isinstance(threads, int) and threads >= 1):
        raise InputError(f"threads: expected a positive integer, got {threads!r}")
    if backend == "torch":
        import torch

        torch.set_num_threads(threads)
    else:
        import cv2

        cv2.setNumThreads(threads)


def load_detector(path, backend="auto", device="cpu", threads: int | None = None, **kw) -> Detector:
    """A detector for a model file: ``.onnx`` → OpenCV DNN, anything else → TorchScript.

    ``threads``: CPU threads of the forward pass (:func:`set_threads`; None: the library's default).
    """
    path = Path(path)
    if not path.is_file():
        raise MissingFileError(f"{path}: model file not found")
    if backend == "auto":
        backend = "opencv" if path.suffix.lower() == ".onnx" else "torch"
    if backend == "opencv":
        if device != "cpu":
            raise InputError("--device: the OpenCV backend runs on the CPU only")
        det = OpenCVDetector(path, **kw)
    elif backend == "torch":
        det = TorchDetector(path, device=device, **kw)
    else:
        raise InputError(f"backend: expected auto, torch or opencv, got {backend!r}")
    set_threads(backend, threads)
    return det
