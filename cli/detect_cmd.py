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

    from objsearch.detector import image_size, load_detector, read_image
    from objsearch.fileio import atomic_path, dumps_record

    from .options import refuse_outputs

    if plot_dir:
        refuse_outputs([Path(plot_dir) / (Path(p).stem + ".png") for p in images], list(images) + [model], overwrite,
                       folders=[plot_dir])
    for path in images:  # every image's size from its header, before the model loads or a line is written
        image_size(path)
    det = load_detector(model, backend=backend, device=device, threshold=threshold, iou=iou, layout=layout,
                        input_size=input_size, threads=threads)
    for i, path in enumerate(images, 1):
        img = read_image(path)
        dets = det.detect(img)
        sys.stdout.write(dumps_record({"image": path, "width": img.shape[1], "height": img.shape[0],
                                       "detections": [d.record() for d in dets]}) + "\n")
        sys.stdout.flush()
        if plot_dir:
            out = img.copy()
            for d in dets:
                x1, y1, x2, y2 = (int(round(v)) for v in d.box)
                cv2.rectangle(out, (x1, y1), (x2, y2), (0, 200, 255), 2)
                text = f"{d.cls} {d.score:.2f}"
                (tw, th), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, 0.5, 1)
                x, y = label_origin((x1, y1, x2, y2), (tw, th + base), out.shape)
                cv2.rectangle(out, (x, y - th - base), (x + tw, y), (0, 0, 0), -1)
                cv2.putText(out, text, (x, y - base), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 200, 255), 1)
            dest = Path(plot_dir) / (Path(path).stem + ".png")
            dest.parent.mkdir(parents=True, exist_ok=True)
            with atomic_path(dest, overwrite=overwrite) as tmp:
                cv2.imwrite(str(tmp), out)
        note(f"[{i}/{len(images)}] {path}: {len(dets)} detection(s)")


def label_origin(box, size, shape):
    """Bottom-left corner (x, y) [px] of a box's label: above the box, or just inside its top edge
    when the box touches the image's top, and never past the right edge (labels were cut off)."""
    x1, y1, _, _ = box
    w, h = size
    x = int(min(max(x1, 0), max(shape[1] - w, 0)))
    y = int(y1 - 2 if y1 - 2 - h >= 0 else min(max(y1, 0) + h + 2, shape[0]))
    return x, y
