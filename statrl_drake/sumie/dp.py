"""The dynamic-programming baseline of §7.4.3 (after Xie et al. 2011).

DP discretises the brush's continuous choices: at each step ``t`` there is a fixed set of
``M`` footprint candidates, and it searches the best sequence over them. Our lattice:

- stages at arc lengths ``s_0 = 0``, ``s_{t+1} = s_t + w(s_t)/3`` along the medial axis
  (``w`` the half-width, so a footprint on the axis moves by ``r/3`` as in §7.4.2.2);
- at each stage, ``M`` candidate centres spread evenly across the stroke's section,
  ``P(s_t) + delta n(s_t)`` with ``delta`` from ``-0.9 w_R`` to ``0.9 w_L``; each candidate's
  radius and tip come from Actions 2 and 3 of the chosen style, exactly as for the agent
  (:func:`statrl_drake.sumie.brush.posture`); invalid ones are excluded.

The reward of a move needs the previous move too (``omega`` is the direction of motion and
``E_posture`` its change), so the DP runs over pairs of consecutive candidates: a Viterbi
recursion with ``M^2`` states and ``M^3`` transitions per stage, which is why its time grows
so fast with ``M``. The DP maximises the same reward as the agent, in either reading
(``reward``, :mod:`.brush`). Ties between paths (frequent when a move's reward is capped at
1) are broken towards candidates near the axis, by a ``1e-9 |d|`` term. One simplification:
inside the recursion the coverage label ``l`` of a move looks at the previous footprint only
(the full label needs the whole path). The best path is then scored with the exact reward
(:func:`evaluate_footprints`), the number reported.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from statrl_drake.sumie import brush as _b

__all__ = ["DPResult", "dp_stroke", "evaluate_footprints"]

_TIE = 1e-9
"""Tie-break weight on ``|d|`` of a candidate (far below any reward difference)."""


@dataclass(frozen=True)
class DPResult:
    """The DP's stroke: footprints (``centres``, ``radii``, ``tips``), exact ``rewards`` of
    its moves, ``n_candidates``, and ``seconds`` of search."""

    centres: np.ndarray
    radii: np.ndarray
    tips: np.ndarray
    rewards: np.ndarray
    n_candidates: int
    seconds: float

    def discounted_return(self, gamma: float) -> float:
        return float(self.rewards @ (gamma ** np.arange(self.rewards.shape[0])))


def _stages(bank, k, n_moves):
    shape = bank.shapes[k]
    s = [0.0]
    for _ in range(n_moves):
        w = float(np.interp(s[-1], np.arange(shape.half_width.size), shape.half_width))
        nxt = s[-1] + max(w, _b.R_MIN) / 3.0
        if nxt > shape.length:
            break
        s.append(nxt)
    return np.array(s)


def _candidates(bank, k, s, m, style):
    """Candidate footprints ``(T+1, M)``: centres, radii, tips, validity, features."""
    shape = bank.shapes[k]
    n_st = s.shape[0]
    idx_axis = np.arange(shape.half_width.size)
    wl = np.interp(s, idx_axis, shape.left_width)
    wr = np.interp(s, idx_axis, shape.right_width)
    frac = np.linspace(-0.9, 0.9, m) if m > 1 else np.zeros(1)
    delta = np.where(frac[None, :] >= 0, frac[None, :] * wl[:, None], frac[None, :] * wr[:, None])
    kk = np.full(n_st, k, np.intp)
    p = np.stack([bank.at_arc(kk, bank.axis[..., 0], s), bank.at_arc(kk, bank.axis[..., 1], s)], 1)
    th = bank.at_arc(kk, np.unwrap(bank.theta, axis=1), s)
    normal = np.stack([np.sin(th), -np.cos(th)], 1)
    centres = p[:, None, :] + delta[..., None] * normal[:, None, :]
    flat = centres.reshape(-1, 2)
    kf = np.full(flat.shape[0], k, np.intp)
    idx, arc, theta, dl = bank.nearest(kf, flat)
    r, tip, ok = _b.posture(bank, kf, flat, idx, dl, style)
    heading = np.arctan2(flat[:, 1] - tip[:, 1], flat[:, 0] - tip[:, 0])
    feats = np.stack(
        [
            _b.wrap_angle(heading - theta),
            _b.relative_offset(dl, r),
            bank.at_arc(kf, bank.kappa, arc),
            bank.at_arc(kf, bank.kappa, arc + np.maximum(r, 0) / 3.0),
            theta,
        ],
        1,
    )
    shape2 = (n_st, m)
    return (
        centres,
        r.reshape(shape2),
        tip.reshape(n_st, m, 2),
        ok.reshape(shape2),
        feats.reshape(n_st, m, 5),
    )


def _move_terms(c_prev, c_next, f_next, r_next, r_prev):
    """``omega`` of moves ``prev -> next`` (M, M) and their leading-rim coverage label."""
    v = c_next[None, :, :] - c_prev[:, None, :]
    beta = np.arctan2(v[..., 1], v[..., 0])
    omega = _b.wrap_angle(beta - f_next[None, :, 4])
    ang = beta[..., None] + _b.RIM
    px = c_next[None, :, 0, None] + r_next[None, :, None] * np.cos(ang)
    py = c_next[None, :, 1, None] + r_next[None, :, None] * np.sin(ang)
    dx = px - c_prev[:, None, 0, None]
    dy = py - c_prev[:, None, 1, None]
    covered = dx * dx + dy * dy < (r_prev[:, None, None] - 1e-6) ** 2
    label = (1.0 - covered.mean(axis=2)) >= _b.NEW_AREA
    return omega, label


def dp_stroke(
    bank: _b.ShapeBank,
    shape_index: int,
    style: str,
    n_candidates: int,
    n_moves: int = 32,
    gamma: float = 0.99,
    reward: str = _b.DEFAULT_REWARD,
) -> DPResult:
    """The DP's best stroke of at most ``n_moves`` moves on one shape, over pair states,
    for the reward reading ``reward`` (:mod:`.brush`)."""
    _b.check_style(style)
    _b.check_reward(reward)
    m = int(n_candidates)
    if m < 1:
        raise ValueError(f"n_candidates must be >= 1, got {n_candidates}")
    start = time.perf_counter()
    k = int(shape_index)
    s = _stages(bank, k, n_moves)
    centres, radii, tips, ok, feats = _candidates(bank, k, s, m, style)
    # Stage 0 is the start footprint: the candidate nearest the axis.
    first = int(np.argmin(np.abs(feats[0, :, 1]) + 1e9 * ~ok[0]))
    n_st = s.shape[0]
    tau1, tau2 = _b.TAU[style]
    neg = -1e18
    # value[i, j]: best discounted sum of the moves so far ending with stage t-1 = i, t = j.
    omega01, label01 = _move_terms(
        centres[0, [first]], centres[1], feats[1], radii[1], radii[0, [first]]
    )
    old0 = np.array([0.0, feats[0, first, 0], feats[0, first, 1]])
    new = np.stack([omega01[0], feats[1, :, 0], feats[1, :, 1]], 1)
    r01 = _reward(new, old0[None, :], feats[1], label01[0], style, reward)
    value = np.full((m, m), neg)
    value[first] = np.where(ok[1], r01, neg)
    omega_prev = np.zeros((m, m))
    omega_prev[first] = omega01[0]
    back = []
    for t in range(1, n_st - 1):
        omega_jk, label_jk = _move_terms(
            centres[t], centres[t + 1], feats[t + 1], radii[t + 1], radii[t]
        )
        # Reward of move j -> k given the move i -> j (its omega): (i, j, k).
        e_loc = (
            tau1 * np.abs(omega_jk)
            + tau2 * (np.abs(feats[t + 1, :, 1]) + 5.0 * (np.abs(feats[t + 1, :, 1]) > 1))[None, :]
        )
        e_pk = (
            _b.posture_change(feats[t + 1, None, :, 0], feats[t, :, None, 0])
            + _b.posture_change(feats[t + 1, None, :, 1], feats[t, :, None, 1])
        ) / 3.0  # (j, k)
        e_om = _b.posture_change(omega_jk[None, :, :], omega_prev[:, :, None]) / 3.0  # (i, j, k)
        gain = (2.0 + np.abs(feats[t + 1, :, 2]) + np.abs(feats[t + 1, :, 3]))[None, None, :]
        energy = (e_loc + e_pk)[None, :, :] + e_om
        r_move = np.where(label_jk[None, :, :], _b.bounded(gain, energy, reward), 0.0)
        # Ties (common with the capped reward) go to the candidate nearest the axis.
        total = (
            value[:, :, None] + gamma**t * r_move - _TIE * np.abs(feats[t + 1, :, 1])[None, None, :]
        )
        total = np.where(ok[t + 1][None, None, :], total, neg)
        best_i = np.argmax(total, axis=0)  # (j, k)
        value = np.take_along_axis(total, best_i[None], axis=0)[0]
        back.append(best_i)
        omega_prev = omega_jk
    j, kk = np.unravel_index(np.argmax(value), value.shape)
    path = [kk, j]
    for best_i in reversed(back):
        i = best_i[path[-1], path[-2]]
        path.append(i)
    path = path[::-1]
    if n_st == 2:
        path = [first, int(np.argmax(value[first]))]
    rows = np.arange(len(path))
    c = centres[rows, path]
    seconds = time.perf_counter() - start
    rewards, r, q = evaluate_footprints(bank, k, style, c, reward)
    return DPResult(c, r, q, rewards, m, seconds)


def _reward(new, old, f_next, label, style, reward):
    feats = np.concatenate([new, f_next[:, 2:4], label[:, None].astype(float)], 1)
    oldf = np.concatenate([old.repeat(new.shape[0], 0), np.zeros((new.shape[0], 3))], 1)
    return _b.reward_of(feats, oldf, np.zeros(new.shape[0], bool), style, reward)


def evaluate_footprints(
    bank: _b.ShapeBank,
    shape_index: int,
    style: str,
    centres: np.ndarray,
    reward: str = _b.DEFAULT_REWARD,
):
    """Exact rewards (reading ``reward``) of the moves through a sequence of footprint centres.

    Radii and tips come from Actions 2 and 3 at each centre; ``omega`` is the direction of
    each move; the coverage label looks at every earlier circle, as in :func:`.brush.step`.
    Returns ``(rewards (F-1,), radii (F,), tips (F, 2))``.
    """
    c = np.asarray(centres, dtype=float)
    f = c.shape[0]
    k = np.full(f, int(shape_index), np.intp)
    idx, arc, theta, delta = bank.nearest(k, c)
    r, tip, ok = _b.posture(bank, k, c, idx, delta, style)
    state = _b.start_state(bank, k[:1], style, capacity=f + 1)
    state.centre[0], state.radius[0], state.tip[0] = c[0], r[0], tip[0]
    state.heading[0] = np.arctan2(c[0, 1] - tip[0, 1], c[0, 0] - tip[0, 0])
    state.velocity_angle[0] = theta[0]
    state.near[0], state.arc[0], state.axis_angle[0], state.delta[0] = (
        idx[0],
        arc[0],
        theta[0],
        delta[0],
    )
    state.circles[0, 0] = [c[0, 0], c[0, 1], r[0]]
    rewards = np.zeros(f - 1)
    for t in range(f - 1):
        beta = np.arctan2(c[t + 1, 1] - c[t, 1], c[t + 1, 0] - c[t, 0])
        old = _b.features(bank, state)
        new_state = state.copy()
        new_state.centre[0], new_state.radius[0], new_state.tip[0] = c[t + 1], r[t + 1], tip[t + 1]
        new_state.heading[0] = np.arctan2(c[t + 1, 1] - tip[t + 1, 1], c[t + 1, 0] - tip[t + 1, 0])
        new_state.velocity_angle[0] = beta
        new_state.near[0], new_state.arc[0] = idx[t + 1], arc[t + 1]
        new_state.axis_angle[0], new_state.delta[0] = theta[t + 1], delta[t + 1]
        label = _b.uncovered_fraction(
            state, c[t + 1 : t + 2], np.maximum(r[t + 1 : t + 2], 0), np.array([beta])
        )
        new_state.label[0] = float(label[0] >= _b.NEW_AREA)
        feats = _b.features(bank, new_state)
        rewards[t] = _b.reward_of(feats, old, np.array([not ok[t + 1]]), style, reward)[0]
        slot = new_state.n_circles[0] % new_state.circles.shape[1]
        new_state.circles[0, slot] = [c[t + 1, 0], c[t + 1, 1], r[t + 1]]
        new_state.n_circles[0] += 1
        state = new_state
    return rewards, r, tip
