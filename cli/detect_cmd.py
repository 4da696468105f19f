"""``objsearch detect``: run a detector on images."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from .options import handle_errors, note, overwrite_opt


@click.command("detect")
@click.argument("images", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("--model", required=True, type=click.Path(dir_okay=False), help="TorchScript (.pt/.torchscript) or ONNX (.onnx) YOLO model.")
@click.option("--backend", type=click.Choice(["auto", "torch", "opencv"]), default="auto", show_default=True)
@click.option("--device", type=click.Choice(["cpu", "cuda"]), default="cpu", show_default=True)
@click.option("--threshold", type=click.FloatRange(0, 1), default=0.5, show_default=True, help="Minimum score.")
@click.option("--iou", type=click.FloatRange(0, 1), default=0.45, show_default=True, help="NMS overlap threshold.")
@click.option("--layout", type=click.Choice(["auto", "v5", "v8"]), default="auto", show_default=True, help="YOLO output layout.")
@click.option("--input-size", type=click.IntRange(min=32), default=640, show_default=True)
@click.option("--plot", "plot_dir", type=click.Path(file_okay=False), default=None, help="Folder for images with the boxes drawn.")
@click.option("--threads", type=click.IntRange(min=1), default=None,
              help="CPU threads of the forward pass [default: the backend's, one per core; 1 on a robot whose "
                   "CPU also navigates, see docs/performance.md].")
@overwrite_opt
@handle_errors
def detect(images, model, backend, device, threshold, iou, layout, input_size, plot_dir, threads, overwrite):
    """Detect objects in images: one JSON line per image with its detections.

    \b
    Example:
      objsearch detect frames/*.jpg --model yolov8n.onnx --threshold 0.4 --plot boxes/
    """
    import cv2

    from objsearch.detector import load_detector
    from objsearch.errors import InputError
    from objsearch.fileio import atomic_path, dumps_record

    det = load_detector(model, backend=backend, device=device, threshold=threshold, iou=iou, layout=layout,
                        input_size=input_size, threads=threads)
    for i, path in enumerate(images, 1):
        img = cv2.imread(path, cv2.IMREAD_COLOR)
        if img is None:
            raise InputError(f"{path}: cannot read the image")
        dets = det.detect(img)
        sys.stdout.write(dumps_record({"image": path, "width": img.shape[1], "height": img.shape[0],
                                       "detections": [d.record() for d in dets]}) + "\n")
        sys.stdout.flush()
        if plot_dir:
            out = img.copy()
            for d in dets:
                x1, y1, x2, y2 = (int(round(v)) for v in d.box)
                cv2.rectangle(out, (x1, y1), (x2, y2), (0, 200, 255), 2)
                cv2.putText(out, f"{d.cls} {d.score:.2f}", (x1, max(12, y1 - 4)), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 200, 255), 1)
            dest = Path(plot_dir) / (Path(path).stem + ".png")
            dest.parent.mkdir(parents=True, exist_ok=True)
            with atomic_path(dest, overwrite=overwrite) as tmp:
                cv2.imwrite(str(tmp), out)
        note(f"[{i}/{len(images)}] {path}: {len(dets)} detection(s)")
