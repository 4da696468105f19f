"""Frames per second at 640x480 on the CPU for both detector backends, and the decode/NMS overhead.

    python benchmarks/detector.py

The model is a small YOLOv8-shaped network built here (4 strided convolutions to an 80 x 80 grid of
84 channels = 6,400 candidates, the output layout of a real YOLOv8 at 640 px), exported to
TorchScript and ONNX; weights are random, so the boxes are meaningless but the tensor sizes and the
decoding work are those of a real model. Both backends run the same file pair in the same process.
"""

import tempfile
import time
import warnings
from pathlib import Path

import numpy as np


def build(d):
    import torch

    class TinyYolo(torch.nn.Module):
        def __init__(self):
            super().__init__()
            c = [3, 16, 32, 64, 84]
            self.body = torch.nn.Sequential(*[m for i in range(4) for m in
                                              (torch.nn.Conv2d(c[i], c[i + 1], 3, stride=2, padding=1), torch.nn.SiLU())])

        def forward(self, x):
            y = self.body(x)  # (1, 84, 40, 40) at 640 px after 4 strides
            y = torch.nn.functional.interpolate(y, scale_factor=2.0)  # 80 x 80 grid
            y = torch.sigmoid(y)
            return y.flatten(2) * torch.cat([torch.full((1, 4, 1), 640.0), torch.full((1, 80, 1), 0.6)], dim=1)

    torch.manual_seed(0)
    m = TinyYolo().eval()
    ts, onnx = Path(d) / "tiny.torchscript", Path(d) / "tiny.onnx"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        torch.jit.trace(m, torch.zeros(1, 3, 640, 640)).save(str(ts))
        torch.onnx.export(m, torch.zeros(1, 3, 640, 640), str(onnx), dynamo=False)
    return ts, onnx


def main():
    import os

    from objsearch.detector import load_detector

    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())} ({os.cpu_count()} cores)")
    frame = np.random.default_rng(0).integers(0, 255, (480, 640, 3), dtype=np.uint8)
    fps = {}
    with tempfile.TemporaryDirectory() as d:
        ts, onnx = build(d)
        # threads alternate within a backend so that both see the same load; 1 thread is the reference
        for name, path in (("torch (TorchScript)", ts), ("opencv (ONNX)", onnx)):
            for threads in (1, 2, 1, 2):
                det = load_detector(path, threshold=0.25, threads=threads)  # thousands of candidates reach NMS
                for _ in range(3):
                    det.detect(frame)
                det.timing = {"forward_s": 0.0, "post_s": 0.0, "frames": 0}
                n = 15
                t = time.perf_counter()
                for _ in range(n):
                    dets = det.detect(frame)
                dt = (time.perf_counter() - t) / n
                f = det.timing
                fps.setdefault((name, threads), []).append(1 / dt)
                print(f"{name:20s} {threads} thread{'s' if threads > 1 else ' '}: {1 / dt:6.1f} fps at 640x480 "
                      f"({dt * 1000:.1f} ms/frame: forward {f['forward_s'] / n * 1000:.1f} ms, "
                      f"decode+NMS {f['post_s'] / n * 1000:.2f} ms, {len(dets)} boxes after NMS)")
    for name in ("torch (TorchScript)", "opencv (ONNX)"):
        one, two = np.mean(fps[(name, 1)]), np.mean(fps[(name, 2)])
        print(f"{name:20s}: 2 threads give {two / one:.2f}x the frame rate of 1 thread ({two:.1f} against {one:.1f} fps)")
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
