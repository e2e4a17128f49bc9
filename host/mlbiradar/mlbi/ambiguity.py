"""Track-level ambiguity hypothesis: a Viterbi path over each target's candidate lines.

A single detection at 12-15 dB picks the wrong ideal line (a jump of ~0.3 in direction
cosine, ~18 deg, for 6:13) in a quarter of the frames; the true direction, however, moves
smoothly.  So per target we keep, for every detection, the K best joint candidates of the
ML search (estimator.py) and choose the *sequence* of candidates that minimises

    sum_t  J_t(k_t) / 2   +   sum_t  T(k_{t-1}, k_t)

where J/2 is the negative log-likelihood of candidate k (Gaussian phase errors) and T is
the motion prior: the (u, w) of consecutive candidates may differ by the noise of both plus
what a target of lateral speed <= V_LAT_MAX can move in dt at range R,

    T = |d(u, w)|^2 / (2 (sigma_prev^2 + sigma_cur^2 + (V_LAT_MAX dt / R)^2)), capped.

A change of (n1, n2) at a wrap boundary keeps (u, w) continuous and costs nothing; a flip
to a neighbouring line costs ~ (0.3 / sigma)^2 / 2, so one bad frame cannot flip the track.
The cap bounds what a single gross outlier (clutter, a mis-associated detection) can do to
its neighbours.  Online (per frame) the forward recursion gives a causal decision; at the
end the backtracked path is the smoothed one.

Detections are grouped into per-target sequences here by range continuity (the angle
stage runs before the tracker), see :func:`build_sequences`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, List, Optional

import numpy as np

#: largest lateral (cross-range) speed the motion prior allows, m/s (fast drone)
V_LAT_MAX_MPS = 25.0
#: largest lateral acceleration of the second-order (smoothness) prior, m/s^2
A_LAT_MAX_MPS2 = 4.0
#: the constant-rate extrapolation is used when the new gap is at most this many old gaps
MAX_EXTRAPOLATION = 4.0
#: candidates worse than the best of their detection by more than this (nats x 2) are dropped
PRUNE_DELTA = 50.0
#: cap of one transition cost (nats): a single outlier frame costs at most 2 x this
TRANSITION_CAP = 40.0
#: sequence association gates
GATE_RANGE_M = 6.0
GATE_SPEED_MPS = 30.0  #: largest range rate assumed when predicting range over a gap
MAX_GAP_S = 6.0
ANGLE_WEIGHT_M = 10.0
ANGLE_SCALE = 0.05


def transition_cost(uw_prev, s2_prev, uw_cur, s2_cur, dt, range_m) -> np.ndarray:
    """(Kp, Kc) first-order (speed) costs between candidate sets (s2_*: scalars or (K,)).
    Per-component arithmetic on 2-D arrays: the same operations, in the same order, as a
    sum over a trailing axis of length 2, without its reduction overhead (the per-frame path)."""
    dx = uw_prev[:, None, 0] - uw_cur[None, :, 0]
    dy = uw_prev[:, None, 1] - uw_cur[None, :, 1]
    d2 = dx * dx
    d2 += dy * dy
    q = V_LAT_MAX_MPS * abs(dt) / max(range_m, 1.0)
    s2_prev, s2_cur = np.asarray(s2_prev, float), np.asarray(s2_cur, float)
    var = (s2_prev[:, None] if s2_prev.ndim else s2_prev) + (s2_cur[None, :] if s2_cur.ndim else s2_cur) + q * q
    d2 /= 2 * var
    return np.minimum(d2, TRANSITION_CAP, out=d2)


def acceleration_cost(uw2, s2_2, uw1, s2_1, uw0, s2_0, dt1, dt0, range_m) -> np.ndarray:
    """(K2, K1, K0) second-order costs: candidate k0 at t against the constant-rate
    extrapolation of (k2 at t-2, k1 at t-1); the residual may hold the noise of all three
    and what a lateral acceleration <= A_LAT_MAX does in the step.  dt1 = t-1 - (t-2),
    dt0 = t - (t-1).  Frames of a sparse campaign are seconds apart, where the speed bound
    alone is too loose to reject a neighbouring line and the smoothness of the motion is not."""
    g = dt0 / dt1
    px = uw1[None, :, 0] + g * (uw1[None, :, 0] - uw2[:, None, 0])  # (K2, K1) prediction
    py = uw1[None, :, 1] + g * (uw1[None, :, 1] - uw2[:, None, 1])
    d2 = np.subtract(uw0[None, None, :, 0], px[:, :, None])  # (K2, K1, K0), in place below
    dy = np.subtract(uw0[None, None, :, 1], py[:, :, None])
    np.multiply(d2, d2, out=d2)
    np.multiply(dy, dy, out=dy)
    d2 += dy
    acc = A_LAT_MAX_MPS2 * dt0 * (dt0 + dt1) / 2 / max(range_m, 1.0)
    var = s2_0 + (1 + g) ** 2 * s2_1 + g * g * s2_2 + acc * acc
    d2 /= 2 * var
    return np.minimum(d2, TRANSITION_CAP, out=d2)


class PathState:
    """Forward recursion of the track-level hypothesis over pair states (k_{t-1}, k_t):
    delta[i, j] is the best cost of a path ending with candidates i, j.  Used per frame
    (online, causal decision) and, with back-pointers, for the offline Viterbi.

    Candidates whose cost exceeds the detection's best by more than PRUNE_DELTA (a
    likelihood ratio of e^-25) are dropped before the recursion: at high SNR one or two
    survive, which is what keeps the per-frame cost small; at low SNR the evidence per
    frame is weak and all K stay."""

    def __init__(self, keep_back: bool = False):
        self.delta = None  # (K,) after one step, (K1, K0) after more (active candidates)
        self.uw = []  # last two active candidate sets
        self.s2 = []
        self.t = []
        self.keep_back = keep_back
        self.back: list = []
        self.active: list = []  # per step: original indices of the active candidates

    def step(self, cost, uw, s2, t, r) -> int:
        cost = np.asarray(cost, float)
        best = float(cost.min())
        if not math.isfinite(best):
            best = 0.0
        act = np.flatnonzero(cost <= best + PRUNE_DELTA)
        if len(act) == 0:
            act = np.array([int(np.argmin(cost))])
        ca = cost[act]
        em = ca / 2
        if not np.isfinite(ca).all():
            em = np.where(np.isfinite(ca), em, 1e9)
        uw = np.asarray(uw, float)[act]
        K = len(em)
        if self.delta is None:
            self.delta = em.copy()
            bp = None
            choice = int(np.argmin(em))
        elif K == 1 and self.delta.shape[-1] == 1 and not self.keep_back:
            # one candidate now and one before: whatever the costs, the normalised state is
            # the single entry 0 and the choice is that candidate (the common high-SNR case)
            self.delta = np.zeros((1, 1))
            choice = 0
        else:
            dt0 = t - self.t[-1]
            v = transition_cost(self.uw[-1], self.s2[-1], uw, s2, dt0, r)
            if self.delta.ndim == 1:  # second step: (K1,) -> (K1, K0)
                new = self.delta[:, None] + v + em[None, :]
                bp = None
            else:
                dt1 = self.t[-1] - self.t[-2]
                use_acc = dt1 > 0 and dt0 / dt1 <= MAX_EXTRAPOLATION
                tot = self.delta[:, :, None] + v[None, :, :]  # (K2, K1, K0)
                if use_acc:
                    tot += acceleration_cost(self.uw[-2], self.s2[-2], self.uw[-1], self.s2[-1],
                                             uw, s2, dt1, dt0, r)
                if self.keep_back:
                    bp = np.argmin(tot, axis=0)  # (K1, K0): best k2
                    new = np.take_along_axis(tot, bp[None], 0)[0] + em[None, :]
                else:  # online: the same minimum, no back-pointers needed
                    bp = None
                    new = tot.min(axis=0) + em[None, :]
            new -= new.min()  # only differences matter
            self.delta = new
            choice = int(np.argmin(new.min(axis=0)))
        if self.keep_back:
            self.back.append(bp)
            self.active.append(act)
        self.uw = (self.uw + [uw])[-2:]
        self.s2 = (self.s2 + [s2])[-2:]
        self.t = (self.t + [t])[-2:]
        return int(act[choice])

    def backtrack(self) -> np.ndarray:
        """Original candidate index per step of the best path."""
        T = len(self.back)
        path = np.zeros(T, int)
        if T == 0:
            return path
        if self.delta.ndim == 1:
            path[0] = int(np.argmin(self.delta))
        else:
            i, j = np.unravel_index(int(np.argmin(self.delta)), self.delta.shape)
            path[-1], path[-2] = j, i
            for t in range(T - 1, 1, -1):
                path[t - 2] = self.back[t][path[t - 1], path[t]]
        return np.array([self.active[t][path[t]] for t in range(T)], int)


def viterbi(cost: np.ndarray, uw: np.ndarray, s2: np.ndarray, t: np.ndarray,
            r: np.ndarray) -> np.ndarray:
    """Best candidate index per step (smoothed).  cost (T, K) = J (inf allowed), uw (T, K, 2),
    s2 (T,) variance of u and of w per detection, t (T,) times, r (T,) ranges."""
    ps = PathState(keep_back=True)
    for i in range(len(cost)):
        ps.step(cost[i], uw[i], float(s2[i]), float(t[i]), float(r[i]))
    return ps.backtrack()


@dataclass
class _Seq:
    ids: List[int] = field(default_factory=list)  #: detection indices
    t: List[float] = field(default_factory=list)
    r: List[float] = field(default_factory=list)
    vr: List[float] = field(default_factory=list)
    path: "PathState" = None  #: online forward recursion (set by the angle stage)
    last_uw: Optional[np.ndarray] = None  #: direction chosen at the last detection

    def predict(self, t: float) -> float:
        if len(self.r) >= 2 and self.t[-1] > self.t[-2]:
            k = min(len(self.r) - 1, 5)
            v = (self.r[-1] - self.r[-1 - k]) / (self.t[-1] - self.t[-1 - k])
        else:
            v = self.vr[-1]
        return self.r[-1] + v * (t - self.t[-1])


class SequenceBuilder:
    """Greedy nearest-range association of detections into per-target sequences, usable
    per frame (online) or on a whole list.  One detection per sequence per frame.

    ``seqs`` maps sequence number -> _Seq (numbers count up from 0).  Only sequences seen
    within MAX_GAP_S can take a detection; they are kept in a live list, so a frame costs
    O(live sequences), not O(all sequences ever started).  ``forget(t)`` (bounded, live
    use) drops the sequences that can no longer be continued and trims every sequence's
    history to what the range prediction needs."""

    #: entries of a sequence's history kept by forget(): _Seq.predict looks 5 back
    KEEP_HISTORY = 8

    def __init__(self):
        self.seqs: Dict[int, _Seq] = {}
        self._next = 0
        self._live: List[int] = []
        self._t_max = -math.inf

    def _live_at(self, t: float) -> List[int]:
        if t >= self._t_max:
            # time never goes back: a sequence past the gap never comes back either
            self._t_max = t
            self._live = [k for k in self._live if t - self.seqs[k].t[-1] <= MAX_GAP_S]
            return self._live
        return [k for k, s in self.seqs.items() if t - s.t[-1] <= MAX_GAP_S]  # out-of-order input

    def forget(self, t: float) -> None:
        """Drop sequences dead at time t (no longer in the live list) and trim the others."""
        live = set(self._live_at(t))
        for k in [k for k in self.seqs if k not in live]:
            del self.seqs[k]
        n = self.KEEP_HISTORY
        for s in self.seqs.values():
            if len(s.t) > 2 * n:
                del s.ids[:-n], s.t[:-n], s.r[:-n], s.vr[:-n]

    def add_frame(self, idx: List[int], t: float, r: np.ndarray, vr: np.ndarray,
                  cand_uw: Optional[List[np.ndarray]] = None) -> List[int]:
        """Assign the detections idx (one frame) to sequences; returns sequence numbers.
        cand_uw: per detection its candidate directions (K, 2): two targets in one range
        gate are told apart by how far their nearest candidate is from each sequence's
        last direction (ANGLE_WEIGHT_M of range mismatch per ANGLE_SCALE of (u, w))."""
        live = self._live_at(t)
        pairs = []
        for k in live:
            s = self.seqs[k]
            pred = s.predict(t)
            gate = GATE_RANGE_M + 0.5 * GATE_SPEED_MPS * 0.2 * (t - s.t[-1])
            for j in range(len(idx)):
                d = abs(r[j] - pred)
                if d <= gate:
                    score = d
                    if cand_uw is not None and s.last_uw is not None:
                        dd = cand_uw[j] - s.last_uw  # nearest candidate: sqrt of the least squared norm
                        da = math.sqrt(float(np.min(dd[:, 0] * dd[:, 0] + dd[:, 1] * dd[:, 1])))
                        score += ANGLE_WEIGHT_M * min(1.0, da / ANGLE_SCALE)
                    pairs.append((score, k, j))
        out = [-1] * len(idx)
        used = set()
        for d, k, j in sorted(pairs):
            if k in used or out[j] != -1:
                continue
            used.add(k)
            out[j] = k
        for j in range(len(idx)):
            if out[j] == -1:
                self.seqs[self._next] = _Seq()
                self._live.append(self._next)
                out[j] = self._next
                self._next += 1
            s = self.seqs[out[j]]
            s.ids.append(idx[j])
            s.t.append(float(t))
            s.r.append(float(r[j]))
            s.vr.append(float(vr[j]))
        return out


def build_sequences(frame: np.ndarray, t: np.ndarray, r: np.ndarray, vr: np.ndarray) -> np.ndarray:
    """Sequence label per detection (offline)."""
    sb = SequenceBuilder()
    lab = np.full(len(t), -1, int)
    order = np.argsort(t, kind="stable")
    frames = frame[order]
    cut = np.flatnonzero(np.diff(frames)) + 1
    for grp in np.split(order, cut):
        if len(grp) == 0:
            continue
        res = sb.add_frame(list(grp), float(t[grp[0]]), r[grp], vr[grp])
        lab[grp] = res
    return lab


def consistency_mask(t: np.ndarray, r: np.ndarray, u: np.ndarray, w: np.ndarray,
                     sig: np.ndarray, n_nb: int = 3, n_sigma: float = 5.0) -> np.ndarray:
    """The paper's last step: keep only angles whose evolution is consistent with the
    smooth range/speed history of the target.  For each detection (of one sequence, in
    time order) a straight line in time is fitted, weighted by 1/sigma^2, to (u, w) of its
    n_nb neighbours on each side (up to two neighbours that do not fit it themselves are
    dropped); the point is consistent when it lies within n_sigma of that line, plus what a
    lateral acceleration of A_LAT_MAX can bend the path over the neighbours' time span."""
    from .geometry import inv2

    T = len(t)
    ok = np.ones(T, bool)
    uw = np.stack([u, w], 1)
    for i in range(T):
        nb = np.r_[max(0, i - n_nb):i, i + 1:min(T, i + n_nb + 1)]
        if len(nb) < 3:
            continue
        span = float(np.max(np.abs(t[nb] - t[i])))
        bend = 0.5 * A_LAT_MAX_MPS2 * span ** 2 / max(r[i], 1.0)
        for _ in range(3):
            tt = t[nb] - t[i]
            wt = 1.0 / np.maximum(sig[nb], 1e-6) ** 2
            Amat = np.stack([np.ones(len(nb)), tt], 1)
            AtW = Amat.T * wt
            # 2 x 2 normal equations in closed form (LAPACK per call is slow for this size)
            Ninv = inv2(AtW @ Amat + 1e-12 * np.eye(2))
            coef = Ninv @ (AtW @ uw[nb])
            var0 = float(Ninv[0, 0])  # prediction variance of the fitted line at t_i
            res_nb = np.linalg.norm(Amat @ coef - uw[nb], axis=1)
            excess = res_nb - (n_sigma * sig[nb] + bend)
            worst = int(np.argmax(excess))
            if excess[worst] <= 0 or len(nb) <= 3:
                break
            nb = np.delete(nb, worst)
        lim = n_sigma * np.sqrt(sig[i] ** 2 + var0) + bend
        ok[i] = np.linalg.norm(uw[i] - coef[0]) <= lim
    return ok


def line_posterior(cost: np.ndarray, k: int) -> float:
    """Probability of candidate k among the detection's candidates, from their costs
    (J/2 = negative log-likelihood, flat prior)."""
    c = np.asarray(cost, float)
    c = c[np.isfinite(c)]
    if len(c) == 0:
        return 0.0
    return float(1.0 / np.sum(np.exp(-(c - cost[k]) / 2)))


#: white-acceleration density of the offline angle smoother, (m/s^2)^2 per Hz, lateral
SMOOTH_ACC_MPS2 = 1.0


def rts_smooth(t: np.ndarray, r: np.ndarray, uw: np.ndarray, cov: np.ndarray):
    """Fixed-interval (Rauch-Tung-Striebel) smoother of one sequence's (u, w) with a
    constant-rate model per axis and white lateral acceleration SMOOTH_ACC_MPS2 at the
    target's range (in direction-cosine units: a / R).  The axes are smoothed apart (the
    small u-w correlation of the measurement is dropped), which keeps every matrix 2 x 2
    and closed form.  Inputs are the chosen per-frame directions and covariances; returns
    smoothed (T, 2) and their (T, 2, 2) (diagonal) covariance.  The per-frame angles stay
    what the tracker gets (independent measurements); this is the track-level refinement
    reported beside them."""
    from .geometry import inv2

    T = len(t)
    xs_out = np.zeros((T, 2))
    var_out = np.zeros((T, 2, 2))
    dt = np.r_[0.0, np.diff(t)]
    q = (SMOOTH_ACC_MPS2 / np.maximum(r, 1.0)) ** 2
    for ax in range(2):
        x = np.zeros((T, 2))
        P = np.zeros((T, 2, 2))
        xp = np.zeros((T, 2))
        Pp = np.zeros((T, 2, 2))
        R = cov[:, ax, ax]
        for k in range(T):
            if k == 0:
                xp[k] = (uw[0, ax], 0.0)
                Pp[k] = np.diag([R[0], 1.0])
            else:
                F = np.array([[1.0, dt[k]], [0.0, 1.0]])
                xp[k] = F @ x[k - 1]
                Pp[k] = F @ P[k - 1] @ F.T + q[k] * np.array([[dt[k] ** 3 / 3, dt[k] ** 2 / 2],
                                                                 [dt[k] ** 2 / 2, dt[k]]])
            S = Pp[k, 0, 0] + R[k]
            K = Pp[k, :, 0] / S
            x[k] = xp[k] + K * (uw[k, ax] - xp[k, 0])
            P[k] = Pp[k] - np.outer(K, Pp[k, 0, :])
        xs, Ps = x.copy(), P.copy()
        for k in range(T - 2, -1, -1):
            F = np.array([[1.0, dt[k + 1]], [0.0, 1.0]])
            C = P[k] @ F.T @ inv2(Pp[k + 1])
            xs[k] = x[k] + C @ (xs[k + 1] - xp[k + 1])
            Ps[k] = P[k] + C @ (Ps[k + 1] - Pp[k + 1]) @ C.T
        xs_out[:, ax] = xs[:, 0]
        var_out[:, ax, ax] = Ps[:, 0, 0]
    return xs_out, var_out
