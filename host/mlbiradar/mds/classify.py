"""The track classifier: multinomial logistic regression on standardised features and
their pairwise products (a quadratic decision surface).

Small enough for the board's ARM cores (12 features -> 90 terms -> 3 classes: a 90 x 3
weight matrix, NumPy only); its parameters
live in ``mds/model.json`` beside this file, written by ``python -m mlbiradar.mds.train``.
A track is ``unknown`` when the classifier is not confident (max posterior below
:data:`MIN_CONFIDENCE`) or when its evidence is too thin (fewer than :data:`MIN_FRAMES`
frames, or a body SNR below :data:`MIN_BODY_SNR_DB`); ``class_confidence`` is then the
posterior of the best class all the same.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, Mapping, Optional, Sequence, Tuple

import numpy as np

from ..errors import InputError, read_json
from .features import FEATURES, vector
from .herm import detect_threshold

MODEL_PATH = Path(__file__).with_name("model.json")
CLASSES = ("drone", "bird", "clutter")
UNKNOWN = "unknown"
MIN_CONFIDENCE = 0.6
MIN_FRAMES = 2
MIN_BODY_SNR_DB = 8.0
#: "clutter" needs evidence of absence: the weakest rotor plateau (relative to the body)
#: we must be able to rule out, and the z it must have reached had it been there
CLUTTER_PLATEAU_DB = -15.0
CLUTTER_EVIDENCE_Z = 5.0
N_CHANNELS = 5


@dataclass
class Model:
    classes: Tuple[str, ...]
    features: Tuple[str, ...]
    mean: np.ndarray
    scale: np.ndarray
    W: np.ndarray  #: (n_features, n_classes)
    b: np.ndarray  #: (n_classes,)
    meta: dict

    def proba(self, X: np.ndarray) -> np.ndarray:
        Z = (expand(np.atleast_2d(X), self.meta["x_mean"], self.meta["x_scale"]) - self.mean) / self.scale
        s = Z @ self.W + self.b
        s -= s.max(axis=1, keepdims=True)
        e = np.exp(s)
        return e / e.sum(axis=1, keepdims=True)

    def to_json(self) -> dict:
        return {"classes": list(self.classes), "features": list(self.features),
                "mean": self.mean.tolist(), "scale": self.scale.tolist(),
                "W": self.W.tolist(), "b": self.b.tolist(), "meta": self.meta}

    def save(self, path: Path) -> None:
        path = Path(path)
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(json.dumps(self.to_json(), indent=1))
        os.replace(tmp, path)


def expand(X: np.ndarray, x_mean, x_scale) -> np.ndarray:
    """Standardise the raw features and append their pairwise products (i <= j)."""
    Z = (np.asarray(X, float) - np.asarray(x_mean)) / np.asarray(x_scale)
    iu = np.triu_indices(Z.shape[1])
    return np.hstack([Z, (Z[:, :, None] * Z[:, None, :])[:, iu[0], iu[1]]])


def load(path: Optional[Path] = None) -> Model:
    path = Path(path or MODEL_PATH)
    d = read_json(path, missing="classifier model not found: run python -m mlbiradar.mds.train")
    for key in ("classes", "features", "mean", "scale", "W", "b"):
        if key not in d:
            raise InputError(path, key, "missing key")
    if tuple(d["features"]) != FEATURES:
        raise InputError(path, "features", f"model was trained on other features than {FEATURES}",
                         value=d["features"])
    W = np.asarray(d["W"], float)
    nf = len(FEATURES)
    n_terms = nf + nf * (nf + 1) // 2
    if W.shape != (n_terms, len(d["classes"])):
        raise InputError(path, "W", f"shape must be ({n_terms}, {len(d['classes'])})", value=W.shape)
    for key in ("x_mean", "x_scale"):
        if len(d.get("meta", {}).get(key, [])) != nf:
            raise InputError(path, f"meta.{key}", f"must hold {nf} numbers")
    return Model(tuple(d["classes"]), tuple(d["features"]), np.asarray(d["mean"], float),
                 np.asarray(d["scale"], float), W, np.asarray(d["b"], float), d.get("meta", {}))


def fit(X: np.ndarray, y: np.ndarray, classes: Sequence[str] = CLASSES, l2: float = 1e-3,
        iters: int = 3000, lr: float = 0.5, meta: Optional[dict] = None) -> Model:
    """Multinomial logistic regression by full-batch gradient descent (NumPy only)."""
    X = np.asarray(X, float)
    x_mean = X.mean(axis=0)
    x_scale = X.std(axis=0)
    x_scale = np.where(x_scale > 1e-9, x_scale, 1.0)
    Q = expand(X, x_mean, x_scale)
    mean = Q.mean(axis=0)
    scale = Q.std(axis=0)
    scale = np.where(scale > 1e-9, scale, 1.0)
    Z = (Q - mean) / scale
    n, d = Z.shape
    k = len(classes)
    Y = np.zeros((n, k))
    Y[np.arange(n), y] = 1
    # balance the classes
    wcls = n / (k * np.maximum(Y.sum(axis=0), 1))
    ws = (Y * wcls).sum(axis=1)
    W = np.zeros((d, k))
    b = np.zeros(k)
    for _ in range(iters):
        s = Z @ W + b
        s -= s.max(axis=1, keepdims=True)
        P = np.exp(s)
        P /= P.sum(axis=1, keepdims=True)
        G = (P - Y) * ws[:, None] / n
        W -= lr * (Z.T @ G + l2 * W)
        b -= lr * G.sum(axis=0)
    meta = dict(meta or {}, x_mean=x_mean.tolist(), x_scale=x_scale.tolist())
    return Model(tuple(classes), FEATURES, mean, scale, W, b, meta)


def plateau_detectability_z(feats: Mapping[str, float], n_frames: int) -> float:
    """z a rotor plateau CLUTTER_PLATEAU_DB below the body would reach in the far band
    (beyond 5 m/s of the body; ~78 % of the band at 2x padding) of this track's map."""
    n = 2 ** feats["log2_chirps"]
    n_far = 0.78 * n * 2
    body = 10 ** (feats["body_snr_db"] / 10)
    sigma = np.sqrt(n_far / (N_CHANNELS * max(n_frames, 1)))
    return float(body * 10 ** (CLUTTER_PLATEAU_DB / 10) / sigma)


#: confidence given to "drone" decided by a detected HERM comb (false detections measured
#: at < 2 %: none in 189 tracks without rotors, docs/mds.md)
HERM_DRONE_CONFIDENCE = 0.98


def decide(model: Model, feats: Mapping[str, float], n_frames: int) -> Tuple[str, float, Dict[str, float]]:
    """(class, confidence, posteriors) of one track.  A static target without visible
    micro-Doppler is "clutter" only when its SNR and length would have shown a drone's
    rotor plateau; otherwise it is "unknown" (a hovering drone too far to show its rotors
    looks exactly like a fixed reflector)."""
    p = model.proba(vector(feats))[0]
    post = {c: float(v) for c, v in zip(model.classes, p)}
    j = int(np.argmax(p))
    conf = float(p[j])
    cls = model.classes[j]
    if conf < MIN_CONFIDENCE or n_frames < MIN_FRAMES or feats["body_snr_db"] < MIN_BODY_SNR_DB:
        cls = UNKNOWN
    elif cls == "clutter" and plateau_detectability_z(feats, n_frames) < CLUTTER_EVIDENCE_Z:
        cls = UNKNOWN
    found = feats.get("herm_found")
    found = feats["herm_z"] >= detect_threshold(n_frames) if found is None else bool(found)
    if found and n_frames >= MIN_FRAMES and feats["body_snr_db"] >= MIN_BODY_SNR_DB:
        # a detected HERM comb is itself a calibrated test for rotors (no detection on 189
        # tracks without rotors, docs/mds.md): it decides "drone" whatever the model says
        # (the model, fitted on the part's generator, can put a far hovering drone with a
        # weak comb nearer to clutter)
        cls = "drone"
        conf = max(post.get("drone", 0.0), HERM_DRONE_CONFIDENCE)
    return cls, conf, post
