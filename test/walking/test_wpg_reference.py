"""
The horizon schedule and the QP of eq. (2) against recorded references and a slow computation.

``data/wpg_reference.npz`` was recorded from the generator before its schedule and QP build
were vectorised (commit 233589b): the inputs and outputs of ``gait.build_schedule`` and
``HerdtQP.build`` at re-plans of three walks over the benchmark's reference schedule (default
parameters; one previewed footstep with 0.8 s single support, so the last single support never
ends within the horizon; three previewed footsteps), the QP matrices of a subset, and the CoM
and landed footsteps of the benchmark's 60 s walk. The QP is also rebuilt here independently,
row by row from the cost and constraint definitions of eq. (2) as written in ``mpc``'s module
docstring (stacked weighted residuals, ``H = sum w A'A``, ``g = -sum w A'b``).
"""

import json
from pathlib import Path

from humanoid_vs_ros.tools.bench import wpg as bench_wpg
from humanoid_vs_ros.walking import WalkingPatternGenerator, WPGParams
from humanoid_vs_ros.walking.gait import build_schedule, FootRef, Phase, PhaseState
from humanoid_vs_ros.walking.lipm import prediction_matrices
from humanoid_vs_ros.walking.mpc import HerdtQP
import numpy as np
import pytest

DATA = np.load(Path(__file__).resolve().parent / 'data' / 'wpg_reference.npz')
SETS = ('d', 'm1', 'm3')
PHASES = list(Phase)
SIDES = ('left', 'right')
INF = 1e20


def _params(name):
    return WPGParams(**json.loads(str(DATA[f'{name}_params'])))


def _get(name, key):
    return DATA[f'{name}_{key}']


def _inputs(name, i):
    """Arguments of ``build_schedule`` for recorded case ``i`` of set ``name``."""
    ps = _get(name, 'ps')[i]
    feet = _get(name, 'feet')[i]
    target = _get(name, 'target')[i]
    flags = _get(name, 'flags')[i]
    phase = PhaseState(PHASES[ps[0]], int(ps[1]), SIDES[ps[2]], bool(ps[3]), bool(ps[4]))
    ref = None
    if target[0]:
        ref = FootRef(SIDES[int(target[1])], target[2:4].copy(), float(target[4]), int(target[5]))
    return (phase, {'left': feet[0].copy(), 'right': feet[1].copy()}, ref, bool(flags[0]),
            bool(flags[1]), _get(name, 'v_base')[i].copy(), float(_get(name, 'trunk_yaw')[i]),
            _params(name))


def _landing_row(land):
    f, p = land.foot, land.prev
    return [SIDES.index(f.side), f.xy[0], f.xy[1], f.yaw, f.var,
            SIDES.index(p.side), p.xy[0], p.xy[1], p.yaw, p.var, land.tick, float(land.final)]


def _cases(name):
    return range(len(_get(name, 'ps')))


def _close(actual, expected, what):
    scale = max(1.0, float(np.max(np.abs(expected), initial=0.0)))
    np.testing.assert_allclose(actual, expected, rtol=0.0, atol=1e-12 * scale, err_msg=what)


@pytest.mark.parametrize('name', SETS)
def test_schedule_matches_recorded(name):
    """Every array of the preview to 1e-12, phases, footstep slots and landing times exactly."""
    arrays = ('centre_known', 'centre_weight', 'cons_known', 'row_n', 'row_lo', 'row_hi',
              'ref_offset', 'vel_ref')
    exact = [0, 4, 5, 9, 10, 11]   # sides, variable indices, landing sample, final flag
    for i in _cases(name):
        sched = build_schedule(*_inputs(name, i))
        for key in arrays:
            _close(np.asarray(getattr(sched, key)), _get(name, key)[i], f'{name}[{i}].{key}')
        np.testing.assert_array_equal(sched.used, _get(name, 'used')[i])
        assert sched.walking == bool(_get(name, 'walking')[i])
        phases = [[PHASES.index(p.phase), p.tick, SIDES.index(p.stance), int(p.final),
                   int(p.endless)] for p in sched.phases]
        np.testing.assert_array_equal(phases, _get(name, 'phases')[i])
        count = int(_get(name, 'n_landings')[i])
        assert len(sched.landings) == count
        for got, expect in ((sched.variables, _get(name, 'variables')[i]),
                            (sched.landings, _get(name, 'landings')[i][:count])):
            got = np.reshape([_landing_row(v) for v in got], expect.shape)
            np.testing.assert_array_equal(got[:, exact], expect[:, exact])
            _close(got, expect, f'{name}[{i}] footsteps')


@pytest.mark.parametrize('name', SETS)
def test_qp_matches_recorded(name):
    """The whole chain (schedule, then H, g, C, l, u) on the recorded QPs, to 1e-12."""
    params = _params(name)
    mpc = HerdtQP(params)
    for j, i in enumerate(_get(name, 'qp_case')):
        sched = build_schedule(*_inputs(name, i))
        qp = mpc.build(_get(name, 'state')[i], sched, _get(name, 'hist_com')[i],
                       _get(name, 'hist_ref')[i])
        _close(qp.H, _get(name, 'qp_H')[_get(name, 'qp_H_index')[j]], f'{name}[{i}].H')
        for key in ('g', 'C', 'l', 'u'):
            _close(getattr(qp, key), _get(name, f'qp_{key}')[j], f'{name}[{i}].{key}')


def reference_qp(params, state, hist_com, hist_ref, rec):
    """
    Eq. (2) rebuilt residual by residual from a recorded schedule ``rec`` (dict of arrays).

    Decision vector ``[u_x (N), f_x (m), u_y (N), f_y (m)]``. While walking the velocity is the
    window mean ``(c_i - c_(i-L)) / (L T)`` against the mean reference over periods
    ``i-L+1 .. i`` (past CoM from ``hist_com``, past references from ``hist_ref``).
    """
    n, m = params.horizon, params.n_footsteps
    T, L = params.sampling_period, params.n_velocity_window
    P = prediction_matrices(T, n, params.com_height, params.gravity)
    nv = 2 * (n + m)

    def col_u(d):
        return slice(d * (n + m), d * (n + m) + n)

    def col_f(d, j):
        return d * (n + m) + n + j

    rows, targets, weights = [], [], []

    def residual(a, b, w):
        rows.append(a)
        targets.append(b)
        weights.append(w)

    for d in range(2):
        for i in range(n):
            a = np.zeros(nv)
            a[col_u(d).start + i] = 1.0
            residual(a, 0.0, params.alpha)
        for i in range(1, n + 1):
            a = np.zeros(nv)
            if rec['walking']:
                a[col_u(d)] += P.pos_u[i - 1] / (L * T)
                const = P.pos_s[i - 1] @ state[:, d]
                back = i - L
                if back >= 1:
                    a[col_u(d)] -= P.pos_u[back - 1] / (L * T)
                    const -= P.pos_s[back - 1] @ state[:, d]
                elif back == 0:
                    const -= state[0, d]
                else:
                    const -= hist_com[i - 1, d]
                const /= L * T
                refs = [rec['vel_ref'][q - 1, d] if q >= 1 else hist_ref[q + L - 2, d]
                        for q in range(i - L + 1, i + 1)]
                residual(a, np.mean(refs) - const, params.beta)
            else:
                a[col_u(d)] = P.vel_u[i - 1]
                residual(a, rec['vel_ref'][i - 1, d] - P.vel_s[i - 1] @ state[:, d],
                         params.beta)
        for i in range(n):
            a = np.zeros(nv)
            a[col_u(d)] = P.zmp_u[i]
            for j in range(m):
                a[col_f(d, j)] -= rec['centre_weight'][i, j]
            centre = rec['centre_known'][i, d] + rec['ref_offset'][i, d]
            residual(a, centre - P.zmp_s[i] @ state[:, d], params.gamma)
        for j in range(m):
            a = np.zeros(nv)
            a[col_f(d, j)] = 1.0
            residual(a, rec['variables'][j, 1 + d], params.footstep_regularization)
    A, b, w = np.array(rows), np.array(targets), np.array(weights)
    H = (A * w[:, None]).T @ A
    g = -(A * w[:, None]).T @ b
    C, lo, hi = [], [], []
    for i in range(n):
        zmp_free = P.zmp_s[i] @ state
        for q in range(4):
            nx, ny = rec['row_n'][i, q]
            a = np.zeros(nv)
            a[col_u(0)] = nx * P.zmp_u[i]
            a[col_u(1)] = ny * P.zmp_u[i]
            for j in range(m):
                a[col_f(0, j)] -= nx * rec['centre_weight'][i, j]
                a[col_f(1, j)] -= ny * rec['centre_weight'][i, j]
            offset = nx * (zmp_free[0] - rec['cons_known'][i, 0]) + ny * (
                zmp_free[1] - rec['cons_known'][i, 1])
            C.append(a)
            lo.append(rec['row_lo'][i, q] - offset if rec['row_lo'][i, q] > -INF else -INF)
            hi.append(rec['row_hi'][i, q] - offset if rec['row_hi'][i, q] < INF else INF)
    for j in range(m):
        side, _, _, _, _, _, px, py, pyaw, pvar, _, _ = rec['variables'][j]
        c, s = np.cos(pyaw), np.sin(pyaw)
        if side == 0:
            lateral = (params.step_lateral_min, params.step_lateral_max)
        else:
            lateral = (-params.step_lateral_max, -params.step_lateral_min)
        for (ax, ay), bounds in (((c, s), (params.step_forward_min, params.step_forward_max)),
                                 ((-s, c), lateral)):
            a = np.zeros(nv)
            a[col_f(0, j)] += ax
            a[col_f(1, j)] += ay
            shift = 0.0
            if pvar >= 0:
                a[col_f(0, int(pvar))] -= ax
                a[col_f(1, int(pvar))] -= ay
            else:
                shift = ax * px + ay * py
            C.append(a)
            lo.append(bounds[0] + shift)
            hi.append(bounds[1] + shift)
    return H, g, np.array(C), np.array(lo), np.array(hi)


@pytest.mark.parametrize('name', SETS)
def test_qp_matches_independent_computation(name):
    params = _params(name)
    mpc = HerdtQP(params)
    keys = ('centre_known', 'centre_weight', 'cons_known', 'row_n', 'row_lo', 'row_hi',
            'ref_offset', 'vel_ref', 'walking', 'variables')
    for i in _cases(name):
        rec = {k: _get(name, k)[i] for k in keys}
        state, hc, hr = (_get(name, k)[i] for k in ('state', 'hist_com', 'hist_ref'))
        qp = mpc.build(state, build_schedule(*_inputs(name, i)), hc, hr)
        expect = reference_qp(params, state, hc, hr, rec)
        for key, value in zip(('H', 'g', 'C', 'l', 'u'), expect):
            _close(getattr(qp, key), value, f'{name}[{i}].{key}')


def test_reference_walk_unchanged():
    """The benchmark's 60 s walk: CoM at every control tick and the landed footsteps, 1e-6 m."""
    gen = WalkingPatternGenerator()
    dt = gen.params.control_period
    com = np.array([gen.step(bench_wpg.reference(k * dt)).com_pos[:2]
                    for k in range(len(DATA['walk_com']))])
    landed = np.array([[SIDES.index(s.footstep.side), s.footstep.x, s.footstep.y,
                        s.footstep.yaw, s.footstep.t_land] for s in gen.landed_footsteps])
    expect = DATA['walk_landed']
    assert landed.shape == expect.shape
    np.testing.assert_array_equal(landed[:, 0], expect[:, 0])
    np.testing.assert_allclose(landed[:, 4], expect[:, 4], rtol=0.0, atol=1e-9)
    assert np.max(np.abs(landed[:, 1:4] - expect[:, 1:4])) <= 1e-6
    assert np.max(np.abs(com - DATA['walk_com'])) <= 1e-6
