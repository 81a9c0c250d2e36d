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

from dataclasses import dataclass, field
from enum import Enum
import math
from typing import List, Optional

from humanoid_vs_ros.walking import footsteps as fs
import numpy as np

ROWS = 4    # two-sided ZMP constraint rows per sample
INF = 1e20  # bound of disabled rows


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
    world CoM velocity reference. ``variables``: the m variable landings (unused ones flagged).
    """

    phases: List[PhaseState]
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


def _nominal(prev: FootRef, side: str, v_base, params) -> np.ndarray:
    """Nominal footstep: the reference displacement of one step period beside ``prev``."""
    d = np.array([v_base[0], v_base[1]]) * params.step_period
    local = np.array([d[0], fs.side_sign(side) * params.foot_spacing + d[1]])
    return prev.xy + fs.rotation(prev.yaw) @ local


def build_schedule(ps: PhaseState, feet: dict, target: Optional[FootRef], target_final: bool,
                   walking: bool, v_base, trunk_yaw: float, params) -> Schedule:
    """
    Preview the gait over the horizon from phase ``ps`` (already decided for this period).

    ``ps`` is the current phase state; ``feet`` maps 'left'/'right' to ``[x, y, yaw]`` of the
    feet on the ground (the swing foot's entry is its lift-off pose); ``target`` is the current
    swing target (SINGLE only), known or a variable (``var = 0``); ``target_final`` tells that
    the current landing ends the walk; ``walking`` that the reference is non-zero; ``v_base`` is
    the saturated (vx, vy, wz); ``trunk_yaw`` the current trunk yaw (rad); ``params`` WPGParams.
    """
    n, m = params.horizon, params.n_footsteps
    wz = v_base[2] if walking else 0.0
    refs = {side: FootRef(side, np.asarray(feet[side][:2], dtype=float), float(feet[side][-1]))
            for side in ('left', 'right')}
    variables: List[Landing] = []
    landings: List[Landing] = []
    current_target = target
    if current_target is not None and current_target.var >= 0:
        variables.append(Landing(current_target, refs[ps.stance],
                                 params.n_single - ps.tick, False))
    if current_target is not None:
        landings.append(Landing(current_target, refs[ps.stance], params.n_single - ps.tick,
                                target_final))

    def new_target(stance: str, tick_now: int) -> Optional[FootRef]:
        swing = fs.other_side(stance)
        t_land = tick_now + params.n_single
        prev = refs[stance]
        if walking:
            if len(variables) >= m:
                return None
            yaw_ref = trunk_yaw + wz * t_land * params.sampling_period
            yaw = fs.plan_yaw(prev.yaw, yaw_ref, params.step_turn_max)
            ref = FootRef(swing, _nominal(FootRef(stance, prev.xy, prev.yaw), swing, v_base,
                                          params), yaw, len(variables))
            variables.append(Landing(ref, prev, t_land, False))
        else:
            pose = fs.side_by_side([prev.xy[0], prev.xy[1], prev.yaw], stance,
                                   params.foot_spacing)
            ref = FootRef(swing, pose[:2], float(pose[2]))
        landings.append(Landing(ref, prev, t_land, not walking))
        return ref

    centre_weight = np.zeros((n, m))
    centre_known, cons_known, ref_offset, row_n, row_lo, row_hi = [], [], [], [], [], []
    rect = fs.support_rectangle(params.zmp_margin)
    rect_side = {side: fs.foot_rectangle(side, params.zmp_margin) for side in ('left', 'right')}
    zonotopes = {}
    phases = []
    cx_local, cy_local = fs.support_centre()
    no_rows = (0.0, 0.0, 0.0, 0.0)
    for i in range(1, n + 1):
        final = ps.phase == Phase.SINGLE and landings and landings[-1].final
        nxt = advance(ps, params, final_landing=bool(final))
        if ps.phase == Phase.SINGLE and nxt.phase == Phase.DOUBLE:
            swing = fs.other_side(ps.stance)
            refs[swing] = current_target
        if nxt.phase == Phase.SINGLE and nxt.tick == 0:
            current_target = new_target(nxt.stance, i)
            if current_target is None:
                nxt = PhaseState(Phase.SINGLE, 0, nxt.stance, endless=True)
        ps = nxt
        phases.append(ps)
        a, b, s = transfer(ps, params)
        ra, rb = refs[a], refs[b]
        kx = ky = 0.0
        for ref, w in ((ra, 1.0 - s), (rb, s)):
            if ref.var >= 0:
                centre_weight[i - 1, ref.var] += w
            else:
                kx += w * ref.xy[0]
                ky += w * ref.xy[1]
        centre_known.append((kx, ky))
        ca, sa, cb, sb = math.cos(ra.yaw), math.sin(ra.yaw), math.cos(rb.yaw), math.sin(rb.yaw)
        mc, ms = (1.0 - s) * ca + s * cb, (1.0 - s) * sa + s * sb
        ref_offset.append((mc * cx_local - ms * cy_local, ms * cx_local + mc * cy_local))
        landing = ps.phase == Phase.DOUBLE and ps.tick == 0
        if landing:
            # The landing instant closes a single-support period: the ZMP is still on the old
            # stance foot (a); the transfer starts after it.
            rb = ra
            b = a
        same_yaw = abs(math.remainder(ra.yaw - rb.yaw, 2 * math.pi)) < 1e-9
        if ps.phase != Phase.SINGLE and not landing and ra.var < 0 and rb.var < 0 and same_yaw:
            # Both feet on the ground with one yaw: the hull of their support rectangles,
            # rectangle (+) segment [c_a, c_b] (a zonotope: 3 pairs of parallel edges).
            cons_known.append((ra.xy[0], ra.xy[1]))
            key = (id(ra), id(rb))
            if key not in zonotopes:
                zonotopes[key] = _zonotope_rows(ra.yaw, rb.xy - ra.xy, rect)
            rn, rl, rh = zonotopes[key]
        else:
            cons_known.append((kx, ky))
            # Single support: the stance foot's own outline; transfer: the shared rectangle.
            box = rect_side[a] if (ps.phase == Phase.SINGLE or landing) else rect
            if same_yaw:
                rn = (ca, sa, -sa, ca) + no_rows
                rl = (box[0], box[2], -INF, -INF)
                rh = (box[1], box[3], INF, INF)
            else:
                rn = (ca, sa, -sa, ca, cb, sb, -sb, cb)
                rl = (box[0], box[2], box[0], box[2])
                rh = (box[1], box[3], box[1], box[3])
        row_n.append(rn)
        row_lo.append(rl)
        row_hi.append(rh)
    centre_known = np.array(centre_known)
    cons_known = np.array(cons_known)
    ref_offset = np.array(ref_offset)
    row_n = np.array(row_n).reshape(n, ROWS, 2)
    row_lo = np.array(row_lo)
    row_hi = np.array(row_hi)
    used = np.zeros(m, dtype=bool)
    used[:len(variables)] = True
    # Unused variable slots: dummy steps chained after the last placement (constrained, only
    # regularised), so the QP keeps a constant size and a unique solution.
    while len(variables) < m:
        last = variables[-1].foot if variables else (
            current_target if current_target is not None else refs[ps.stance])
        side = fs.other_side(last.side)
        ref = FootRef(side, _nominal(last, side, v_base if walking else (0.0, 0.0, 0.0), params),
                      last.yaw, len(variables))
        variables.append(Landing(ref, last, n + 1, False))
    if walking:
        yaws = trunk_yaw + wz * params.sampling_period * np.arange(1, n + 1)
        c, s_ = np.cos(yaws), np.sin(yaws)
        vel_ref = np.stack([c * v_base[0] - s_ * v_base[1], s_ * v_base[0] + c * v_base[1]], 1)
    else:
        vel_ref = np.zeros((n, 2))
    return Schedule(phases, centre_known, centre_weight, cons_known, row_n, row_lo, row_hi,
                    ref_offset, vel_ref,
                    variables, used, landings, walking)
