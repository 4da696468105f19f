"""Build priors from a synthetic COCO file at train2017 scale, against pycocotools' COCO() + per-image counts.

    python benchmarks/priors_coco.py [--scale 1.0] [--keep FILE]

The file has train2017's structure and sizes: 118,287 images, 860,001 annotations over 80
categories, polygon segmentations sized so the file is about 448 MB. Both are measured in fresh
processes in the same run; the script prints the ratios the issue asks for (time <= 1/3, memory <= 1/2).
"""

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _util import measure  # noqa: E402

COCO_NAMES = None


def write_synthetic(path, scale=1.0, seed=0):
    rng = np.random.default_rng(seed)
    n_img = int(118_287 * scale)
    n_ann = int(860_001 * scale)
    cats = [{"supercategory": "thing", "id": i + 1 + (i // 10), "name": f"class {i}"} for i in range(80)]
    cat_ids = np.array([c["id"] for c in cats])
    with open(path, "w") as f:
        f.write('{"info": {"description": "synthetic train2017-scale"}, "licenses": [], "images": [')
        for i in range(n_img):
            f.write(("," if i else "") + json.dumps({"license": 1, "file_name": f"{i:012d}.jpg", "coco_url": f"http://x/{i:012d}.jpg",
                                                     "height": 480, "width": 640, "date_captured": "2013-11-14 16:28:13",
                                                     "flickr_url": f"http://farm/{i}.jpg", "id": i + 1}))
        f.write('], "annotations": [')
        img = rng.integers(1, n_img + 1, n_ann)
        cat = cat_ids[rng.integers(0, 80, n_ann)]
        for k in range(n_ann):
            npts = 44  # polygon length that brings the file to train2017's ~448 MB
            seg = np.round(rng.random(npts) * 600, 2).tolist()
            f.write(("," if k else "") + json.dumps({"segmentation": [seg], "area": 1234.5, "iscrowd": 0, "image_id": int(img[k]),
                                                     "bbox": [1.0, 2.0, 30.5, 40.25], "category_id": int(cat[k]), "id": k + 1}))
        f.write('], "categories": ' + json.dumps(cats) + "}")
    return path


def ours(path):
    from objsearch.datasets import read_coco
    from objsearch.vocabulary import Vocabulary

    read_coco(path, Vocabulary())


def reference(path):
    import contextlib
    import io

    from pycocotools.coco import COCO

    with contextlib.redirect_stdout(io.StringIO()):
        coco = COCO(str(path))
    cats = coco.getCatIds()
    idx = {c: j for j, c in enumerate(cats)}
    m = np.zeros((len(coco.getImgIds()), len(cats)), np.uint8)
    for i, img in enumerate(coco.getImgIds()):
        for a in coco.imgToAnns[img]:
            m[i, idx[a["category_id"]]] = 1
    m.astype(np.float32).T @ m.astype(np.float32)


def main():
    import os

    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())} ({os.cpu_count()} cores)")
    ap = argparse.ArgumentParser()
    ap.add_argument("--scale", type=float, default=1.0)
    ap.add_argument("--keep", default=None)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        path = Path(a.keep or Path(d) / "instances_synthetic.json")
        if not path.exists():
            write_synthetic(path, a.scale)
        size = os.path.getsize(path) / 2**20
        t_o, m_o = measure(ours, path)
        t_r, m_r = measure(reference, path)
    print(f"synthetic COCO {size:.0f} MiB (scale {a.scale}):")
    print(f"  objsearch read_coco : {t_o:6.2f} s, peak {m_o:6.0f} MiB")
    print(f"  pycocotools COCO()  : {t_r:6.2f} s, peak {m_r:6.0f} MiB")
    print(f"  time ratio {t_o / t_r:.3f} (need <= 0.333), memory ratio {m_o / m_r:.3f} (need <= 0.5)")
    print(f"load average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
