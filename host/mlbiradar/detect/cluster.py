"""Grouping CFAR hits into targets, and measuring each target's peak.

* Connected cells (8-connectivity) form a group; its peak is the strongest cell.
* A strong target's window side lobes can cross the threshold a few bins away as separate
  groups: a group whose peak lies within ``nms`` bins (Doppler, range) of a stronger peak
  is merged into it (non-maximum suppression); its cells are counted in ``n_cells``.
* Range and Doppler are interpolated with a parabola through the log power of the peak
  and its two neighbours on each axis (the Gaussian interpolator: for Hann-windowed peaks
  its bias is a few hundredths of a bin).  Doppler neighbours wrap (FFT axis).
* The peak's power is the *main-lobe sum*: the noise-subtracted sum of the power over the
  (2 h_d + 1) x (2 h_r + 1) cells around the peak.  By Parseval that sum is the tone's
  whole power whatever its offset from the bin centres, so it needs no straddle or window
  correction; with the noise-normalised calibration it reads the power at the ADC input.
"""
from __future__ import annotations

from typing import List, Tuple

import numpy as np
from scipy import ndimage

_EIGHT = np.ones((3, 3), bool)


#: above this many CFAR hits, connected components come from scipy.ndimage.label on the
#: hits' bounding box; below, from a union-find over the hits themselves (a frame has a
#: few dozen: labelling the whole map for them cost more than the rest of the grouping)
LABEL_MAP_ABOVE = 2000


def _label_hits(hd: np.ndarray, hr: np.ndarray) -> np.ndarray:
    """8-connected component labels 1..n of hits given in raster order (row-major, as
    np.flatnonzero gives them), numbered in order of each component's first hit: the
    numbering scipy.ndimage.label gives.  No wrap-around on either axis (as ndimage)."""
    n = len(hd)
    parent = list(range(n))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    where = {}
    for i, (d, r) in enumerate(zip(hd.tolist(), hr.tolist())):
        where[(d, r)] = i
        # the neighbours that come earlier in raster order: left, and the row above
        for key in ((d, r - 1), (d - 1, r - 1), (d - 1, r), (d - 1, r + 1)):
            j = where.get(key)
            if j is not None:
                a, b = find(i), find(j)
                if a != b:
                    parent[max(a, b)] = min(a, b)  # the root is the component's first hit
    lab = np.empty(n, dtype=np.intp)
    number = {}
    for i in range(n):
        root = find(i)
        if root not in number:
            number[root] = len(number) + 1
        lab[i] = number[root]
    return lab


def group_peaks(det: np.ndarray, power: np.ndarray, nms: Tuple[int, int] = (3, 3)):
    """Returns a list of (d, r, n_cells) for the peaks of the groups of ``det`` (natural
    Doppler order), strongest first, after non-maximum suppression."""
    flat = np.flatnonzero(det)
    if len(flat) == 0:
        return []
    if len(flat) <= LABEL_MAP_ABOVE:
        hd, hr = np.divmod(flat, det.shape[1])
        lab = _label_hits(hd, hr)
        n = int(lab.max())
    else:
        # label only the bounding box of the hits
        cols = np.flatnonzero(det.any(axis=0))
        rows = np.flatnonzero(det.any(axis=1))
        d0, r0 = int(rows[0]), int(cols[0])
        sub = det[d0:int(rows[-1]) + 1, r0:int(cols[-1]) + 1]
        labels, n = ndimage.label(sub, structure=_EIGHT)
        sd, sr = np.nonzero(sub)
        lab = labels[sd, sr]
        hd, hr = sd + d0, sr + r0
    pw = power[hd, hr]
    o = np.lexsort((-pw, lab))  # by group, strongest first within a group
    lo = lab[o]
    first = np.ones(len(o), bool)
    first[1:] = lo[1:] != lo[:-1]
    sizes = np.bincount(lab, minlength=n + 1)[lo[first]].tolist()
    of = o[first]
    pk_d, pk_r = hd[of].tolist(), hr[of].tolist()
    order = np.argsort(-pw[of]).tolist()
    nd = power.shape[0]
    kept: List[list] = []
    for i in order:
        d, r = pk_d[i], pk_r[i]
        for k in kept:
            dd = abs(d - k[0])
            dd = min(dd, nd - dd)
            if dd <= nms[0] and abs(r - k[1]) <= nms[1]:
                k[2] += sizes[i]
                break
        else:
            kept.append([d, r, sizes[i]])
    return [tuple(k) for k in kept]


def _parabolic(lm: float, l0: float, lp: float) -> float:
    den = lm - 2 * l0 + lp
    if den >= 0 or not np.isfinite(den):
        return 0.0
    off = 0.5 * (lm - lp) / den
    return float(min(max(off, -0.5), 0.5))


def interpolate_peak(power: np.ndarray, d: int, r: int) -> Tuple[float, float]:
    """Fractional (Doppler offset, range offset) of a peak, from log power."""
    nd, nr = power.shape
    lg = lambda x: np.log(max(float(x), 1e-300))  # noqa: E731
    l0 = lg(power[d, r])
    od = _parabolic(lg(power[(d - 1) % nd, r]), l0, lg(power[(d + 1) % nd, r]))
    orr = 0.0
    if 0 < r < nr - 1:
        orr = _parabolic(lg(power[d, r - 1]), l0, lg(power[d, r + 1]))
    return od, orr


def mainlobe_sum(power: np.ndarray, d: int, r: int, noise: float, half: Tuple[int, int]) -> float:
    """Noise-subtracted power summed over the main lobe around (d, r)."""
    nd, nr = power.shape
    r0, r1 = max(r - half[1], 0), min(r + half[1] + 1, nr)
    if half[0] <= d < nd - half[0]:
        block = power[d - half[0]:d + half[0] + 1, r0:r1].copy()  # contiguous: sums as below
    else:  # the lobe wraps around the Doppler axis
        block = power[np.ix_(np.arange(d - half[0], d + half[0] + 1) % nd, np.arange(r0, r1))]
    return float(block.sum() - noise * block.size)
