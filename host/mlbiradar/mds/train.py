"""Train the track classifier: ``python -m mlbiradar.mds.train [--n 300] [--seed 1000]``.

Training data come from the part's own slow-time generator (:mod:`.synth`, Chen's rotor
model, flapping wings, wind-blown clutter) with random ranges, SNRs (12-35 dB in the
Doppler cell), speeds, rotor rates, blade brightness, wing beats, frame counts and frame
gaps, for 64 and 256 chirps per frame.  Training seeds start at ``--seed`` (default 1000);
evaluation seeds (``--eval-seed``, default 900000, and the simulator-based test set of
tests/test_mds_accept.py) are disjoint from them, so nothing is evaluated on what it was
fitted to.  Writes ``model.json`` beside this module (temporary file, then rename) and
prints the confusion matrix of the held-out synthetic set.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import List, Tuple

import numpy as np

from ..config import RadarConfig
from . import classify, synth
from .analysis import analyze

CHIRPS = (64, 256)


class _AcceptAll:
    """A stand-in model so analyze() can compute features before a model exists."""

    classes = classify.CLASSES
    features = classify.FEATURES
    meta: dict = {}

    def proba(self, X):
        return np.full((1, len(self.classes)), 1.0 / len(self.classes))

    def out_of_range(self, x, cls):
        return ()


def random_track(rng: np.random.Generator, cls: str, chirps: int, base: RadarConfig = None,
                 snr_range=(12.0, 35.0)) -> synth.Segment:
    cfg = (base or RadarConfig()).replace(chirps_per_frame=chirps)
    n_frames = int(rng.integers(4, 13)) if chirps >= 256 else int(rng.integers(8, 41))
    frame_dt = 0.0 if rng.random() < 0.5 else float(rng.uniform(0.1, 1.0))
    return synth.random_segment(cfg, rng, cls, n_frames=n_frames, frame_dt_s=frame_dt,
                                snr_db=float(rng.uniform(*snr_range)))


def dataset(n_per_class: int, seed0: int, chirps=CHIRPS, snr_range=(12.0, 35.0)):
    """Features X (n, d), labels y and frame counts of n_per_class tracks per class and
    chirp count."""
    X, y, NF = [], [], []
    dummy = _AcceptAll()
    i = 0
    for n in chirps:
        cfg = RadarConfig().replace(chirps_per_frame=n)
        for ci, cls in enumerate(classify.CLASSES):
            for _ in range(n_per_class):
                rng = np.random.default_rng(seed0 + i)
                i += 1
                seg = random_track(rng, cls, n, snr_range=snr_range)
                r = analyze(cfg, seg.records, seg.rows, model=dummy)
                X.append([r.features[k] for k in classify.FEATURES])
                y.append(ci)
                NF.append(len(seg.records))
    return np.array(X), np.array(y), np.array(NF)


def confusion(model: classify.Model, X: np.ndarray, y: np.ndarray, n_frames) -> np.ndarray:
    """Rows: true class; columns: predicted drone, bird, clutter, unknown."""
    labels = list(model.classes) + [classify.UNKNOWN]
    C = np.zeros((len(model.classes), len(labels)), dtype=int)
    for xi, yi, nf in zip(X, y, n_frames):
        f = dict(zip(classify.FEATURES, xi))
        c, _, _ = classify.decide(model, f, n_frames=int(nf))
        C[yi, labels.index(c)] += 1
    return C


def format_confusion(C: np.ndarray, classes=classify.CLASSES) -> str:
    labels = list(classes) + [classify.UNKNOWN]
    out = ["| true \\ predicted | " + " | ".join(labels) + " |",
           "|---|" + "---|" * len(labels)]
    for i, c in enumerate(classes):
        out.append(f"| {c} | " + " | ".join(str(v) for v in C[i]) + " |")
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m mlbiradar.mds.train", description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=300, help="training tracks per class and chirp count")
    ap.add_argument("--seed", type=int, default=1000, help="first training seed")
    ap.add_argument("--eval-n", type=int, default=100, help="held-out tracks per class and chirp count")
    ap.add_argument("--eval-seed", type=int, default=900000, help="first held-out seed")
    ap.add_argument("--out", default=str(classify.MODEL_PATH))
    ap.add_argument("--ranges-only", action="store_true",
                    help="keep the weights of --out; recompute the training set's features and "
                         "store only their per-class ranges (the out-of-distribution guard)")
    a = ap.parse_args(argv)
    t0 = time.time()
    X, y, _ = dataset(a.n, a.seed)
    if a.ranges_only:
        d = json.loads(Path(a.out).read_text())
        d.setdefault("meta", {}).update(classify.training_ranges(X, y))
        d["meta"]["ranges_from"] = {"train_seeds": [a.seed, a.seed + len(y) - 1], "n_per_class_chirps": a.n,
                                    "dataset_seconds": round(time.time() - t0, 1)}
        tmp = Path(a.out).with_name(Path(a.out).name + ".tmp")
        tmp.write_text(json.dumps(d, indent=1))
        os.replace(tmp, a.out)
        print(f"training ranges of {len(y)} synthetic tracks written to {a.out}")
        return 0
    t1 = time.time()
    model = classify.fit(X, y, meta={})
    Xe, ye, nfe = dataset(a.eval_n, a.eval_seed)
    C = confusion(model, Xe, ye, nfe)
    dec = C[:, :3].trace() / C.sum()
    db = C[:2, :2].sum()
    db_acc = (C[0, 0] + C[1, 1]) / max(C[:2].sum(), 1)
    model.meta.update({"trained_with": "mlbiradar.mds.train (synth generator)", "n_per_class_chirps": a.n,
                  "train_seeds": [a.seed, a.seed + len(y) - 1], "eval_seeds": [a.eval_seed, a.eval_seed + len(ye) - 1],
                  "chirps": list(CHIRPS), "heldout_confusion": C.tolist(),
                  "heldout_accuracy": float(dec), "heldout_drone_bird_accuracy": float(db_acc),
                  "dataset_seconds": round(t1 - t0, 1)})
    model.save(a.out)
    print(f"trained on {len(y)} synthetic tracks in {t1 - t0:.0f} s -> {a.out}")
    print("held-out synthetic set (rows true, columns predicted):")
    print(format_confusion(C))
    print(f"accuracy {dec:.3f}; drone/bird accuracy {db_acc:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
