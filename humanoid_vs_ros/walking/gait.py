"""
Gait state machine and the horizon schedule (which foot supports the ZMP at each sample).

Phases (all durations whole sampling periods, so phase changes happen at re-plan instants):
  * ``STANDING``: both feet down, ZMP region around the midpoint (``s = 0.5``); left only when a
    non-zero reference arrives.
  * ``START``: weight transfer to the first stance foot, ``s: 0.5 -> 1``. The first swing foot is
    the one on the side of the lateral reference (or of the turn when there is no lateral part);
    the right foot for pure forward/backward walking. A zero reference during START returns to
    STANDING.
  * ``SINGLE``: the stance foot supports the ZMP while the other foot swings to its target. The
    target is re-optimised at every re-plan until ``freeze_time`` before landing, then frozen;
    the footstep is committed when it lands (end of the phase).
  * ``DOUBLE``: ZMP transfer from the old stance foot to the landed one, ``s: 0 -> 1``. When the
    reference is zero and the landed foot is beside the stance foot, the step is final: ``s`` goes
    ``0 -> 0.5`` and the gait returns to STANDING (feet side by side). A final double support is
    committed: a reference arriving during it waits for STANDING and then START (decision: going
    straight to single support on the landed foot would move the ZMP ~0.08 m away from a CoM
    still above the old stance foot within one period; the CoM diverges and the QP fails).
With a zero reference, every target not yet frozen is a stop step: beside its stance foot at
``foot_spacing`` with the same yaw. The horizon preview assumes the current reference is held.
If the horizon would need more than ``n_footsteps`` new footsteps, the last previewed foot keeps
supporting until the horizon ends (decision; with the defaults it never happens).
"""

import cmath
from dataclasses import dataclass, field
from enum import Enum
import math
from typing import List, Optional, Sequence

from humanoid_vs_ros.walking import footsteps as fs
import numpy as np

ROWS = 4    # two-sided ZMP constraint rows per sample
INF = 1e20  # bound of disabled rows
_FEATURES = 7          # per foot slot: x, y, cos, sin, offset x, offset y, 1
_OUT = 6 + 4 * ROWS    # per sample: centres (3 x 2), row normals (2 ROWS), bounds (2 ROWS)


class Phase(str, Enum):
    """Gait phase."""

    STANDING = 'standing'
    START = 'start'
    SINGLE = 'single'
    DOUBLE = 'double'


@dataclass(frozen=True)
class PhaseState:
    """
    Phase, sampling periods elapsed in it, and the stance foot.

    ``stance``: SINGLE: the supporting foot; START: the foot becoming stance; DOUBLE: the old
    stance foot (the other one has just landed). ``final``: DOUBLE ending in STANDING.
    ``endless``: a SINGLE that never lands (horizon preview beyond ``n_footsteps``).
    """

    phase: Phase
    tick: int = 0
    stance: str = 'left'
    final: bool = False
    endless: bool = False


def advance(ps: PhaseState, params, final_landing: bool = False) -> PhaseState:
    """Phase state one sampling period later; ``final_landing`` marks a landing as final."""
    tick = ps.tick + 1
    if ps.phase == Phase.START and tick >= params.n_start:
        return PhaseState(Phase.SINGLE, 0, ps.stance)
    if ps.phase == Phase.SINGLE and tick >= params.n_single and not ps.endless:
        return PhaseState(Phase.DOUBLE, 0, ps.stance, final=final_landing)
    if ps.phase == Phase.DOUBLE and tick >= params.n_double:
        if ps.final:
            return PhaseState(Phase.STANDING, 0, ps.stance)
        return PhaseState(Phase.SINGLE, 0, fs.other_side(ps.stance))
    return PhaseState(ps.phase, tick, ps.stance, ps.final, ps.endless)


def transfer(ps: PhaseState, params) -> tuple:
    """Return ``(foot_a, foot_b, s)``: ZMP region centre ``(1-s) a + s b`` (sides by name)."""
    if ps.phase == Phase.STANDING:
        return 'left', 'right', 0.5
    if ps.phase == Phase.START:
        return fs.other_side(ps.stance), ps.stance, 0.5 + 0.5 * ps.tick / params.n_start
    if ps.phase == Phase.SINGLE:
        return ps.stance, ps.stance, 1.0
    end = 0.5 if ps.final else 1.0
    return ps.stance, fs.other_side(ps.stance), end * ps.tick / params.n_double


def first_swing_side(v_ref, threshold: float) -> str:
    """Foot that swings first when starting: the side of vy, else of wz, else the right foot."""
    vx, vy, wz = v_ref
    if abs(vy) > threshold:
        return 'left' if vy > 0 else 'right'
    if abs(wz) > threshold:
        return 'left' if wz > 0 else 'right'
    return 'right'


def is_side_by_side(stance_pose, landed_pose, stance_side: str, spacing: float,
                    tol: float = 1e-6) -> bool:
    """Tell whether ``landed_pose`` is the stop pose beside ``stance_pose`` (within ``tol``)."""
    target = fs.side_by_side(stance_pose, stance_side, spacing)
    landed = np.asarray(landed_pose, dtype=float)
    return (float(np.max(np.abs(target[:2] - landed[:2]))) <= tol
            and abs(math.remainder(target[2] - landed[-1], 2 * math.pi)) <= tol)


@dataclass
class FootRef:
    """
    A foot placement in the preview: a QP variable (``var >= 0``) or known (``var = -1``).

    ``xy`` is the known position, or the nominal guess of a variable; ``yaw`` is always known.
    """

    side: str
    xy: np.ndarray
    yaw: float
    var: int = -1


@dataclass
class Landing:
    """A previewed landing: the placed foot, the stance foot it is relative to, the time."""

    foot: FootRef
    prev: FootRef
    tick: int
    final: bool


@dataclass
class Schedule:
    """
    The horizon preview the QP is built from (N samples at ``t_k + i T``, i = 1..N).

    Arrays: ``centre_known (N, 2)`` and ``centre_weight (N, m)`` give the transfer centre
    ``centre_known + centre_weight @ f`` (``f`` the variable footstep coordinates);
    ``ref_offset (N, 2)`` the world offset of the support centre (ZMP reference = centre +
    offset). The ZMP constraint of sample i is ``row_lo <= n . (p_i - c_i) <= row_hi`` for
    ``ROWS`` rows ``row_n (N, ROWS, 2)``, with ``c_i = cons_known + centre_weight @ f``
    (sliding rectangles) or ``c_i = c_a`` (hull of two feet on the ground with one yaw);
    unused rows have ``n = 0`` and infinite bounds. ``vel_ref (N, 2)``:
    world CoM velocity reference. ``variables``: the m variable landings (unused ones flagged);
    ``nominal (m, 2)``: their nominal positions; ``var_keys``: their ``(side, landing sample)``
    and ``var_keys_next`` the same as the next sampling period names them (sample - 1);
    ``phase_names``: the :class:`Phase` of each sample.
    """

    phases: Sequence[PhaseState]
    centre_known: np.ndarray
    centre_weight: np.ndarray
    cons_known: np.ndarray
    row_n: np.ndarray
    row_lo: np.ndarray
    row_hi: np.ndarray
    ref_offset: np.ndarray
    vel_ref: np.ndarray
    variables: List[Landing]
    used: np.ndarray
    landings: List[Landing] = field(default_factory=list)
    walking: bool = True
    nominal: Optional[np.ndarray] = None
    var_keys: Optional[tuple] = None
    var_keys_next: Optional[tuple] = None
    phase_names: Optional[tuple] = None


def _zonotope_rows(yaw: float, delta: np.ndarray, rect: tuple) -> tuple:
    """
    Rows of ``R(yaw) P (+) [0, delta]`` (P = ``rect``) relative to its first corner foot.

    Returns ``(normals (8,) flat, lo (4,), hi (4,))`` as tuples (unused rows: zero, infinite).
    """
    x0, x1, y0, y1 = rect
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = float(delta[0]), float(delta[1])
    p1 = c * dx + s * dy          # along the foot x axis
    p2 = -s * dx + c * dy         # along the foot y axis
    normals = [c, s, -s, c]
    lo = [x0 + min(0.0, p1), y0 + min(0.0, p2)]
    hi = [x1 + max(0.0, p1), y1 + max(0.0, p2)]
    length = math.hypot(dx, dy)
    if length > 1e-9:
        nx, ny = -dy / length, dx / length
        lx, ly = c * nx + s * ny, -s * nx + c * ny      # the normal in the foot frame
        values = [lx * x + ly * y for x in (x0, x1) for y in (y0, y1)]
        normals += [nx, ny, 0.0, 0.0]
        lo += [min(values), -INF]
        hi += [max(values), INF]
    else:
        normals += [0.0, 0.0, 0.0, 0.0]
        lo += [-INF, -INF]
        hi += [INF, INF]
    return tuple(normals), tuple(lo), tuple(hi)


@dataclass(frozen=True)
class _Preview:
    """
    The discrete part of a horizon preview: it depends only on the starting phase and flags.

    Feet are numbered slots: 0 left, 1 right, 2 the current target (if any), then the footsteps
    placed within the horizon (``new_refs``: ``(swing side, stance side, prev slot, landing
    sample, var)``) and the unused variable slots (``dummies``: ``(side, last slot, var)``).
    Per sample: the slots ``a``, ``b`` of the transfer centre ``(1-s) c_a + s c_b``, the weights
    ``w_a``, ``w_b`` (N, 4) applied to a slot's ``[x, y, offset_x, offset_y]`` (the known part
    of the centre, then the support-centre offset), ``b_rows`` (``b``, or ``a`` at a landing
    instant), ``hull_ok`` (both feet on the ground and known: the zonotope applies if their yaws
    agree), ``box`` (0 the shared rectangle, 1/2 the left/right outline) and ``pair`` (index
    into ``pairs``, the slot pairs whose yaw equality decides the rows; -1 when ``a = b_rows``).
    """

    phases: tuple
    new_refs: tuple
    dummies: tuple
    variables: tuple
    landings: tuple
    a: np.ndarray
    b: np.ndarray
    w_a: np.ndarray
    w_b: np.ndarray
    b_rows: tuple
    hull_ok: tuple
    box: tuple
    pairs: tuple
    pair: tuple
    centre_weight: np.ndarray
    used: np.ndarray
    var_keys: tuple
    var_keys_next: tuple
    phase_names: tuple


def _nominal(prev: FootRef, side: str, v_base, params) -> np.ndarray:
    """Nominal footstep: the reference displacement of one step period beside ``prev``."""
    ts = params.step_period
    dx, dy = v_base[0] * ts, fs.side_sign(side) * params.foot_spacing + v_base[1] * ts
    c, s = math.cos(prev.yaw), math.sin(prev.yaw)
    return np.array((prev.xy[0] + (c * dx - s * dy), prev.xy[1] + (s * dx + c * dy)))


def _preview(key: tuple, params) -> _Preview:
    """
    Walk the gait state machine over the horizon on foot slots, without positions.

    The result is eq. (2)'s selection of known feet and variable footsteps and each sample's
    ZMP region layout. ``key = (phase, tick, stance, final, endless, target, target_final,
    walking)`` with ``target = None`` or ``(side, var)``.
    """
    phase, tick, stance, final, endless, target, target_final, walking = key
    n, m = params.horizon, params.n_footsteps
    ps = PhaseState(phase, tick, stance, final, endless)
    refs = {'left': 0, 'right': 1}
    side_of, var_of = ['left', 'right'], [-1, -1]
    variables, landings, new_refs = [], [], []
    current = None
    if target is not None:
        side_of.append(target[0])
        var_of.append(target[1])
        current = 2
        if target[1] >= 0:
            variables.append((2, refs[ps.stance], params.n_single - ps.tick))
        landings.append((2, refs[ps.stance], params.n_single - ps.tick, target_final))

    def new_target(stance_side: str, tick_now: int):
        if walking and len(variables) >= m:
            return None
        swing = fs.other_side(stance_side)
        slot, prev = len(side_of), refs[stance_side]
        var = len(variables) if walking else -1
        side_of.append(swing)
        var_of.append(var)
        t_land = tick_now + params.n_single
        new_refs.append((swing, stance_side, prev, t_land, var))
        if walking:
            variables.append((slot, prev, t_land))
        landings.append((slot, prev, t_land, not walking))
        return slot

    centre_weight = np.zeros((n, m))
    a_slots, b_slots, weights, b_rows, hull_ok, box, pairs, pair, phases = ([] for _ in range(9))
    for i in range(1, n + 1):
        landing_final = ps.phase == Phase.SINGLE and landings and landings[-1][3]
        nxt = advance(ps, params, final_landing=bool(landing_final))
        if ps.phase == Phase.SINGLE and nxt.phase == Phase.DOUBLE:
            refs[fs.other_side(ps.stance)] = current
        if nxt.phase == Phase.SINGLE and nxt.tick == 0:
            current = new_target(nxt.stance, i)
            if current is None:
                nxt = PhaseState(Phase.SINGLE, 0, nxt.stance, endless=True)
        ps = nxt
        phases.append(ps)
        a, b, s = transfer(ps, params)
        ra, rb = refs[a], refs[b]
        ka, kb = var_of[ra] < 0, var_of[rb] < 0
        for slot, w in ((ra, 1.0 - s), (rb, s)):
            if var_of[slot] >= 0:
                centre_weight[i - 1, var_of[slot]] += w
        a_slots.append(ra)
        b_slots.append(rb)
        weights.append((ka * (1.0 - s), kb * s, 1.0 - s, s))
        landing = ps.phase == Phase.DOUBLE and ps.tick == 0
        # The landing instant closes a single-support period: the ZMP is still on the old
        # stance foot (a); the transfer starts after it.
        rows_b = ra if landing else rb
        b_rows.append(rows_b)
        hull_ok.append(ps.phase != Phase.SINGLE and not landing and var_of[ra] < 0
                       and var_of[rows_b] < 0)
        # Single support: the stance foot's own outline; transfer: the shared rectangle.
        box.append(1 + ('left', 'right').index(a) if (ps.phase == Phase.SINGLE or landing)
                   else 0)
        if ra == rows_b:
            pair.append(-1)
        else:
            if (ra, rows_b) not in pairs:
                pairs.append((ra, rows_b))
            pair.append(pairs.index((ra, rows_b)))
    used = np.zeros(m, dtype=bool)
    used[:len(variables)] = True
    # Unused variable slots: dummy steps chained after the last placement (constrained, only
    # regularised), so the QP keeps a constant size and a unique solution.
    dummies = []
    while len(variables) < m:
        last = variables[-1][0] if variables else (
            current if current is not None else refs[ps.stance])
        slot, side = len(side_of), fs.other_side(side_of[last])
        side_of.append(side)
        var_of.append(len(variables))
        dummies.append((side, last, len(variables)))
        variables.append((slot, last, n + 1))
    w = np.array(weights)
    w_a = np.repeat(w[:, 0::2], 2, axis=1)
    w_b = np.repeat(w[:, 1::2], 2, axis=1)
    for arr in (centre_weight, used, w_a, w_b):
        arr.flags.writeable = False
    keys = tuple((side_of[slot], tick) for slot, _, tick in variables)
    return _Preview(tuple(phases), tuple(new_refs), tuple(dummies), tuple(variables),
                    tuple(landings), np.array(a_slots), np.array(b_slots), w_a, w_b,
                    tuple(b_rows), tuple(hull_ok), tuple(box), tuple(pairs), tuple(pair),
                    centre_weight, used, keys, tuple((side, tick - 1) for side, tick in keys),
                    tuple(p.phase for p in phases))


class ScheduleBuilder:
    """
    Horizon previews (:class:`Schedule`) for one parameter set, the discrete part cached.

    Decision: the gait state machine's walk over the horizon (phases, which foot supports
    which sample, which footsteps are variables) depends only on the starting phase and a few
    flags, so it is computed once per such key (:func:`_preview`); a call then only places the
    feet and fills the arrays, a few vector operations instead of a loop over the samples.
    """

    def __init__(self, params):
        """Precompute the support rectangles of ``params``."""
        self.params = params
        margin = params.zmp_margin
        outline = params.foot_outline
        self._boxes = (fs.support_rectangle(outline, margin),
                       fs.foot_rectangle(outline, 'left', margin),
                       fs.foot_rectangle(outline, 'right', margin))
        self._centre = tuple(float(v) for v in fs.support_centre(outline))
        self._k = np.arange(1, params.horizon + 1)
        self._turns = {}
        self._previews = {}
        self._layouts = {}

    def build(self, ps: PhaseState, feet: dict, target: Optional[FootRef], target_final: bool,
              walking: bool, v_base, trunk_yaw: float) -> Schedule:
        """Preview the gait over the horizon from phase ``ps``; see :func:`build_schedule`."""
        params = self.params
        key = (ps.phase, ps.tick, ps.stance, ps.final, ps.endless,
               None if target is None else (target.side, target.var), target_final, walking)
        pv = self._previews.get(key)
        if pv is None:
            pv = self._previews[key] = _preview(key, params)
        left, right = feet['left'], feet['right']
        refs = [FootRef('left', np.asarray(left[:2], dtype=float), float(left[-1])),
                FootRef('right', np.asarray(right[:2], dtype=float), float(right[-1]))]
        if target is not None:
            refs.append(target)
        wz = v_base[2] if walking else 0.0
        for swing, stance, prev_slot, t_land, var in pv.new_refs:
            prev = refs[prev_slot]
            if walking:
                yaw_ref = trunk_yaw + wz * t_land * params.sampling_period
                yaw = fs.plan_yaw(prev.yaw, yaw_ref, params.step_turn_max)
                refs.append(FootRef(swing, _nominal(prev, swing, v_base, params), yaw, var))
            else:
                pose = fs.side_by_side([prev.xy[0], prev.xy[1], prev.yaw], stance,
                                       params.foot_spacing)
                refs.append(FootRef(swing, pose[:2], float(pose[2])))
        v_dummy = v_base if walking else (0.0, 0.0, 0.0)
        for side, last_slot, var in pv.dummies:
            last = refs[last_slot]
            refs.append(FootRef(side, _nominal(last, side, v_dummy, params), last.yaw, var))
        variables = [Landing(refs[slot], refs[prev], tick, False)
                     for slot, prev, tick in pv.variables]
        landings = [Landing(refs[slot], refs[prev], tick, final)
                    for slot, prev, tick, final in pv.landings]
        # Per foot slot the features [x, y, cos, sin, offset_x, offset_y, 1] (offset: the
        # support-centre R(yaw) c); every per-sample array is linear in them except the rows
        # of a two-feet hull, so one sparse product fills them (layout cached per key).
        cx, cy = self._centre
        yaws, features = [], []
        for r in refs:
            c, s = math.cos(r.yaw), math.sin(r.yaw)
            yaws.append(r.yaw)
            features.append((r.xy[0], r.xy[1], c, s, c * cx - s * cy, s * cx + c * cy, 1.0))
        same = tuple(abs(math.remainder(yaws[i] - yaws[j], 2 * math.pi)) < 1e-9
                     for i, j in pv.pairs)
        layout = self._layouts.get((key, same))
        if layout is None:
            layout = self._layouts[(key, same)] = self._layout(pv, same)
        rows, cols, vals, length, hulls = layout
        out = np.bincount(rows, weights=vals * np.array(features).take(cols), minlength=length)
        n = params.horizon
        per_sample = out[:n * _OUT].reshape(n, _OUT)
        for ia, ib, samples in hulls:   # the hull of two feet with one yaw: a zonotope
            rn, rl, rh = _zonotope_rows(yaws[ia], refs[ib].xy - refs[ia].xy, self._boxes[0])
            per_sample[samples, 6:] = rn + rl + rh
        centre_known, ref_offset = per_sample[:, 0:2], per_sample[:, 2:4]
        cons_known = per_sample[:, 4:6]
        row_n = per_sample[:, 6:6 + 2 * ROWS].reshape(n, ROWS, 2)
        row_lo = per_sample[:, 6 + 2 * ROWS:6 + 3 * ROWS]
        row_hi = per_sample[:, 6 + 3 * ROWS:]
        nominal = out[n * _OUT:].reshape(-1, 2)
        if walking:
            # World reference R(theta + wz T k) v as complex products, exp(i wz T k) kept per
            # wz (a held reference turns at one rate).
            turn = self._turns.get(wz)
            if turn is None:
                if len(self._turns) >= 64:
                    self._turns.clear()
                turn = self._turns[wz] = np.exp(1j * wz * params.sampling_period * self._k)
            start = cmath.exp(1j * trunk_yaw) * complex(v_base[0], v_base[1])
            vel_ref = (turn * start).view(float).reshape(n, 2)
        else:
            vel_ref = np.zeros((n, 2))
        return Schedule(pv.phases, centre_known, pv.centre_weight, cons_known, row_n, row_lo,
                        row_hi, ref_offset, vel_ref, variables, pv.used, landings, walking,
                        nominal, pv.var_keys, pv.var_keys_next, pv.phase_names)

    def _layout(self, pv: _Preview, same: tuple) -> tuple:
        """
        Build the sparse map from foot-slot features to the per-sample arrays.

        ``same``: the yaw equalities of ``pv.pairs``. Each sample has ``_OUT`` outputs: known
        centre (2), centre offset (2), constraint centre (2), ZMP row normals (8), lower (4)
        and upper (4) bounds; then the nominal footsteps (2 m). The rows of a sample take one
        of three forms (eq. (2)'s support region): one rectangle (one yaw), the intersection
        of two rectangles (sliding rectangles with two yaws) or, both feet on the ground with
        one yaw, their hull (rectangle (+) segment ``[c_a, c_b]``), which is not linear in the
        features and is left to ``hulls``. Returns ``(rows, cols, vals, length, hulls)``:
        ``out = bincount(rows, vals * features[cols])``, ``hulls`` the ``(slot a, slot b,
        samples)`` to fill.
        """
        nf = _FEATURES
        entries, hulls = [], {}
        one = 6             # column of the constant feature (slot 0)
        for i, (a, b, b_rows) in enumerate(zip(pv.a.tolist(), pv.b.tolist(), pv.b_rows)):
            o = i * _OUT
            wka, wkb, oms, s = pv.w_a[i, 0], pv.w_b[i, 0], pv.w_a[i, 2], pv.w_b[i, 2]
            one_yaw = pv.pair[i] < 0 or same[pv.pair[i]]
            hull = pv.hull_ok[i] and one_yaw
            for q in range(2):
                entries += [(o + q, a * nf + q, wka), (o + q, b * nf + q, wkb),
                            (o + 2 + q, a * nf + 4 + q, oms), (o + 2 + q, b * nf + 4 + q, s)]
                if hull:
                    entries.append((o + 4 + q, a * nf + q, 1.0))
                else:
                    entries += [(o + 4 + q, a * nf + q, wka), (o + 4 + q, b * nf + q, wkb)]
            if hull:
                hulls.setdefault((a, b_rows), []).append(i)
                continue
            x0, x1, y0, y1 = self._boxes[pv.box[i]]
            c_a, s_a, c_b, s_b = a * nf + 2, a * nf + 3, b_rows * nf + 2, b_rows * nf + 3
            entries += [(o + 6, c_a, 1.0), (o + 7, s_a, 1.0), (o + 8, s_a, -1.0),
                        (o + 9, c_a, 1.0)]
            if one_yaw:
                lo, hi = (x0, y0, -INF, -INF), (x1, y1, INF, INF)
            else:
                entries += [(o + 10, c_b, 1.0), (o + 11, s_b, 1.0), (o + 12, s_b, -1.0),
                            (o + 13, c_b, 1.0)]
                lo, hi = (x0, y0, x0, y0), (x1, y1, x1, y1)
            entries += [(o + 14 + q, one, lo[q]) for q in range(ROWS)]
            entries += [(o + 18 + q, one, hi[q]) for q in range(ROWS)]
        base = len(pv.a) * _OUT
        for j, (slot, _, _) in enumerate(pv.variables):
            entries += [(base + 2 * j, slot * nf, 1.0), (base + 2 * j + 1, slot * nf + 1, 1.0)]
        entries = [e for e in entries if e[2] != 0.0]
        rows, cols, vals = (np.array(v) for v in zip(*entries))
        for arr in (rows, cols, vals):
            arr.flags.writeable = False
        hulls = tuple((a, b, np.array(samples)) for (a, b), samples in hulls.items())
        return rows, cols, vals, base + 2 * len(pv.variables), hulls


_BUILDERS = {}


def build_schedule(ps: PhaseState, feet: dict, target: Optional[FootRef], target_final: bool,
                   walking: bool, v_base, trunk_yaw: float, params) -> Schedule:
    """
    Preview the gait over the horizon from phase ``ps`` (already decided for this period).

    ``ps`` is the current phase state; ``feet`` maps 'left'/'right' to ``[x, y, yaw]`` of the
    feet on the ground (the swing foot's entry is its lift-off pose); ``target`` is the current
    swing target (SINGLE only), known or a variable (``var = 0``); ``target_final`` tells that
    the current landing ends the walk; ``walking`` that the reference is non-zero; ``v_base`` is
    the saturated (vx, vy, wz); ``trunk_yaw`` the current trunk yaw (rad); ``params`` WPGParams.
    One :class:`ScheduleBuilder` per distinct parameter set is kept.
    """
    builder = _BUILDERS.get(params)
    if builder is None:
        if len(_BUILDERS) >= 16:
            _BUILDERS.clear()
        builder = _BUILDERS[params] = ScheduleBuilder(params)
    return builder.build(ps, feet, target, target_final, walking, v_base, trunk_yaw)
