"""
Herdt-style linear MPC (paper eq. (2)) as one dense QP per re-plan, solved with ProxSuite.

Decision vector (eq. (2)): ``u_bar = [u_x (N), x_f (m), u_y (N), y_f (m)]``: CoM jerks over the
horizon and the positions of the m previewed footsteps. Cost:
``alpha/2 |u|^2 + beta/2 |v - v_ref|^2 + gamma/2 |p - p_ref|^2 + eps/2 |f - f_nominal|^2`` with
``p_ref`` the support-region centre (selection of eq. (2): known feet and variable footsteps).
The small ``eps`` term (decision) makes the solution unique when a footstep is not yet seen by
any ZMP sample. x and y costs are decoupled and share the Hessian block; the blocks
``alpha I + beta P'P + gamma Pzu'Pzu`` are built once, the rest of the Hessian, the gradient's
linear map and the ZMP-row coefficients once per support phase (they depend only on the centre
weights, and a handful of phases occur).

Decision on the velocity term while walking: ``v`` is the CoM velocity averaged over
``velocity_window`` (one gait cycle, two steps), ``(c_i - c_(i-L)) / (L T)`` (past CoM samples
where the window starts before now), against the same window mean of the reference (past
references included, so a reference change is followed smoothly, without wind-up). The
instantaneous velocity of eq. (2) penalises the lateral sway, which makes the optimum keep the
feet at the minimum spacing and never walk sideways; averaging over a gait cycle leaves the sway
free. With a zero reference (stopping, standing) the instantaneous velocity of eq. (2) is used
as printed.

Constraints ``l <= C u_bar <= u`` (the ``D u <= b`` of eq. (2)), rows of fixed layout so the QP
keeps its size and ProxSuite can be warm-started: per sample 4 two-sided rows (along the axes
of the rotated rectangles ``R_a P`` and ``R_b P``, or the three edge directions of the hull of
two feet on the ground with one yaw; unused rows are zero with infinite bounds), then 2 rows per
footstep (forward and lateral bounds in the previous foot's frame). Every row
involves its own sample's jerk with a non-zero coefficient (``T^3/6 - h T / g``) or its own
footstep, so the constraint set is never empty: the QP is feasible by construction.

Solver: ProxSuite's dense QP, warm-started from the previous solution shifted by one sample.
A solution is accepted only with primal and dual residuals within ``qp_eps_abs`` and the
duality gap within ``qp_duality_gap`` (decision: residuals alone admit a wrong active set, the
gap does not); a failed warm start is retried cold. No active-set polish by default
(``qp_polish``): at ``eps_abs = 1e-10`` the solution agrees with active-set solvers to 1e-5.
"""

from dataclasses import dataclass
import functools
import math
import time
from typing import Optional

from humanoid_vs_ros.walking import footsteps as fs
from humanoid_vs_ros.walking.gait import ROWS
from humanoid_vs_ros.walking.lipm import prediction_matrices
import numpy as np


def _baseline_proxsuite():
    """
    Import ProxSuite's baseline build (SSE2), not its AVX2 / AVX-512 one.

    Decision: the vectorised builds' reductions depend on the alignment of their buffers, so
    one QP gives results 1e-16 apart with the process's memory layout (the size of the
    environment moves it), which the closed loop amplifies to millimetres; the baseline build is
    bit-reproducible, at a small cost per solve. ProxSuite picks its build from
    ``proxsuite.instructionset`` when first imported, so the check is made before it is; a
    process that imported another build first gets a clear error.
    """
    import importlib
    import sys
    import types
    if 'proxsuite' not in sys.modules:
        shim = types.ModuleType('proxsuite.instructionset')
        shim.has_AVX512F = shim.has_AVX2 = lambda: False
        sys.modules['proxsuite.instructionset'] = shim
        try:
            importlib.import_module('proxsuite')
        finally:
            del sys.modules['proxsuite.instructionset']
    import proxsuite as module
    build = getattr(getattr(module, '_submodule', None), '__name__', BASELINE_BUILD)
    if build != BASELINE_BUILD:
        raise ImportError(f'ProxSuite was imported as {build} before the walking QP; import '
                          f'humanoid_vs_ros.walking first (the QP needs {BASELINE_BUILD})')
    return module


#: ProxSuite's build without AVX (see :func:`_baseline_proxsuite`).
BASELINE_BUILD = 'proxsuite.proxsuite_pywrap'
proxsuite = _baseline_proxsuite()
_SOLVED = proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED


@dataclass
class QPProblem:
    """One QP ``min 1/2 x'Hx + g'x  s.t.  l <= Cx <= u``: H (n, n), g (n,), C (n_in, n)."""

    H: np.ndarray
    g: np.ndarray
    C: np.ndarray
    l: np.ndarray
    u: np.ndarray

    def copy(self) -> 'QPProblem':
        """Return a deep copy, for recording benchmark sequences."""
        return QPProblem(self.H.copy(), self.g.copy(), self.C.copy(), self.l.copy(),
                         self.u.copy())


def make_solver(problem: QPProblem, params, max_iter: Optional[int] = None,
                eps_abs: Optional[float] = None):
    """
    Create a ProxSuite dense QP for ``problem`` with the settings of ``params`` (WPGParams).

    Decisions, measured on the benchmark walk's QPs: no Ruiz equilibration (a preconditioner
    computed for one QP is stale for the next, and slower than none); a small ``rho`` and
    initial ``mu_in`` (ProxSuite's warm start restarts from ``default_mu_in``, 0.1 unless set,
    which throws away most of the warm start); ``eps_rel = 0`` so the tolerances are absolute;
    and the duality gap in the stopping test, since residuals below ``eps_abs`` alone admit a
    wrong active set. The infeasibility test is made strict: the QP is feasible by
    construction, and a warm start from a shifted solution can trip its default threshold.
    """
    n, n_in = problem.H.shape[0], problem.C.shape[0]
    qp = proxsuite.proxqp.dense.QP(n, 0, n_in)
    st = qp.settings
    st.eps_abs = params.qp_eps_abs if eps_abs is None else eps_abs
    st.eps_rel = 0.0
    st.max_iter = params.qp_max_iter if max_iter is None else max_iter
    st.verbose = False
    st.eps_primal_inf = 1e-14
    st.default_mu_in = params.qp_mu_in
    st.check_duality_gap = True
    st.eps_duality_gap_abs = max(params.qp_duality_gap, st.eps_abs)
    st.eps_duality_gap_rel = 0.0
    st.initial_guess = proxsuite.proxqp.InitialGuess.NO_INITIAL_GUESS
    qp.init(problem.H, problem.g, None, None, problem.C, problem.l, problem.u,
            compute_preconditioner=params.qp_preconditioner, rho=params.qp_rho)
    return qp


def variable_keys(sched, k_now: int) -> list:
    """Identify each footstep variable by ``(side, absolute landing sample)``."""
    return [(v.foot.side, k_now + v.tick) for v in sched.variables]


@functools.lru_cache(maxsize=256)
def shift_map(keys_prev: tuple, keys: tuple, n: int, m: int) -> tuple:
    """
    Index maps of the one-sample shift of a solution between two consecutive re-plans.

    Footstep variable ``j`` continues the previous plan's variable ``i`` when
    ``keys_prev[i] == keys[j]`` (the last such ``i``). Returns ``(ix, iz, new)``:
    ``x0 = x_prev[ix]``, ``z0 = [z_prev, 0][iz]`` (index ``n_in`` is the appended zero), and
    the new footsteps ``new``.
    """
    n_in = ROWS * n + 2 * m
    ix = np.arange(2 * (n + m))
    for start in (0, n + m):
        ix[start:start + n - 1] += 1
    iz = np.full(n_in, n_in)
    iz[:ROWS * (n - 1)] = np.arange(ROWS, ROWS * n)
    where = {key: i for i, key in enumerate(keys_prev)}
    new = []
    for j, key in enumerate(keys):
        i = where.get(key)
        if i is None:
            new.append(j)
            continue
        ix[n + j], ix[2 * n + m + j] = n + i, 2 * n + m + i
        r_new, r_old = ROWS * n + 2 * j, ROWS * n + 2 * i
        iz[r_new:r_new + 2] = (r_old, r_old + 1)
    for arr in (ix, iz):
        arr.flags.writeable = False
    return ix, iz, tuple(new)


def shift_guess(x_prev, z_prev, keys_prev, keys, nominal, n: int, m: int) -> tuple:
    """
    Shift the previous primal/dual solution by one sample for a warm start.

    Jerks and the ZMP-row duals move one sample earlier (the last sample repeats the jerk and
    has zero duals); footstep coordinates and their row duals follow their ``keys``; new
    footsteps start at ``nominal (m, 2)`` with zero duals. ``z_prev`` may carry one trailing
    zero already (``n_in + 1`` entries). Returns ``(x0, z0)``.
    """
    ix, iz, new = shift_map(tuple(keys_prev), tuple(keys), n, m)
    x0 = x_prev.take(ix)
    for j in new:
        x0[n + j], x0[2 * n + m + j] = nominal[j]
    if len(z_prev) == len(iz):
        z_prev = np.append(z_prev, 0.0)
    return x0, z_prev.take(iz)


def polish(problem: QPProblem, x: np.ndarray, z: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """
    Refine ``x`` by solving the KKT system of the active set that ProxSuite identified.

    Rows with a non-negligible dual ``z`` are held at the bound the dual's sign selects (upper
    for ``z > 0``), and so are rows ProxSuite left at a bound with a vanishing dual. A row whose
    multiplier comes out with the wrong sign is released, a violated row is added, and the
    system solved again (up to six times). The refined point is kept only if it is feasible
    with all multipliers of the right sign (then it is the exact optimum); otherwise ``x`` is
    returned unchanged. This
    removes the ``eps_abs / lambda_min(H)`` error of a first-order solution in the weakly curved
    directions (late jerks) and ProxSuite's occasional extra active row, at the cost of one
    small dense solve.
    """
    scale = max(1.0, float(np.max(np.abs(z)))) if z.size else 1.0
    cx = problem.C @ x
    at_hi = (problem.u - cx) < 1e-9
    at_lo = (cx - problem.l) < 1e-9
    upper = (z > 1e-7 * scale) | (at_hi & ~at_lo)
    lower = ((z < -1e-7 * scale) | (at_lo & ~at_hi)) & ~upper
    rows = np.flatnonzero(upper | lower)
    n = problem.H.shape[0]
    for _ in range(6):  # a few active-set corrections: release wrong signs, add violations
        A = problem.C[rows]
        b = np.where(upper[rows], problem.u[rows], problem.l[rows])
        sign = np.where(upper[rows], 1.0, -1.0)
        k = len(rows)
        kkt = np.zeros((n + k, n + k))
        kkt[:n, :n] = problem.H
        kkt[:n, n:] = A.T
        kkt[n:, :n] = A
        try:
            sol = np.linalg.solve(kkt, np.concatenate([-problem.g, b]))
        except np.linalg.LinAlgError:
            return x
        xp, lam = sol[:n], sol[n:] * sign
        if k > 0 and lam.min() < -1e-12 * scale:
            rows = np.delete(rows, int(np.argmin(lam)))
            continue
        if not np.all(np.isfinite(xp)):
            return x
        cxp = problem.C @ xp
        over, under = cxp - problem.u, problem.l - cxp
        worst = int(np.argmax(np.maximum(over, under)))
        if max(over[worst], under[worst]) <= tol:
            return xp
        if worst in rows:
            return x
        upper[worst] = over[worst] > under[worst]   # hold the violated row at its bound
        rows = np.append(rows, worst)
    return x


class HerdtQP:
    """Builds the QP of eq. (2) from a gait schedule and solves it with warm-started ProxSuite."""

    def __init__(self, params):
        """Precompute the prediction matrices, the cost's linear maps and the Hessian blocks."""
        self.params = params
        n, m = params.horizon, params.n_footsteps
        self.n, self.m = n, m
        self.pred = prediction_matrices(params.sampling_period, n, params.com_height,
                                        params.gravity)
        p = self.pred
        # Gait-cycle averaged velocity while walking: (c_i - c_(i-L)) / (L T); c_(i-L) is a
        # future sample (rows i > L), the present CoM (i = L) or a past one (i < L, history).
        L = params.n_velocity_window
        LT = L * params.sampling_period
        self.window = L
        D = np.eye(n)
        now = np.zeros((n, 3))
        for r in range(n):
            if r - L >= 0:
                D[r, r - L] = -1.0
            elif r - L == -1:
                now[r, 0] = 1.0
        self.avg_u = D @ p.pos_u / LT
        self.avg_s = (D @ p.pos_s - now) / LT
        self.hist_rows = np.arange(n) < L - 1      # rows whose window starts in the past
        self.q_uu_walk = (params.alpha * np.eye(n) + params.beta * self.avg_u.T @ self.avg_u
                          + params.gamma * p.zmp_u.T @ p.zmp_u)
        self.q_uu = (params.alpha * np.eye(n) + params.beta * p.vel_u.T @ p.vel_u
                     + params.gamma * p.zmp_u.T @ p.zmp_u)
        self.n_var = 2 * (n + m)
        self.n_in = ROWS * n + 2 * m
        self.ix_u = slice(0, n)
        self.ix_f = slice(n, n + m)
        self.iy_u = slice(n + m, 2 * n + m)
        self.iy_f = slice(2 * n + m, 2 * n + 2 * m)
        # The gradient of eq. (2) is linear in the stacked data Z = [state (3), past references
        # (L-1), references (N), past CoM (L-1), known centre (N), centre offset (N), nominal
        # footsteps (m)] (one column per axis): g = (G Z)' flattened; the jerk rows of G depend
        # only on the walking flag, the footstep rows on the centre weights W.
        bet, gam = params.beta, params.gamma
        mean_hist = np.zeros((n, L - 1))     # window mean of the reference, past periods
        mean_ref = np.zeros((n, n))          # ... and horizon periods
        for i in range(1, n + 1):
            for q in range(i - L + 1, i + 1):
                if q >= 1:
                    mean_ref[i - 1, q - 1] += 1.0 / L
                else:
                    mean_hist[i - 1, q + L - 2] += 1.0 / L
        past = np.zeros((n, L - 1))
        past[np.flatnonzero(self.hist_rows), np.flatnonzero(self.hist_rows)] = 1.0 / LT
        zu_t = gam * p.zmp_u.T
        self._g_jerk = {
            True: np.hstack([bet * self.avg_u.T @ self.avg_s + zu_t @ p.zmp_s,
                             -bet * self.avg_u.T @ mean_hist, -bet * self.avg_u.T @ mean_ref,
                             -bet * self.avg_u.T @ past, -zu_t, -zu_t, np.zeros((n, m))]),
            False: np.hstack([bet * p.vel_u.T @ p.vel_s + zu_t @ p.zmp_s, np.zeros((n, L - 1)),
                              -bet * p.vel_u.T, np.zeros((n, L - 1)), -zu_t, -zu_t,
                              np.zeros((n, m))])}
        self.rows_of_sample = np.repeat(np.arange(n), ROWS)
        self.zmp_u_rows = p.zmp_u[self.rows_of_sample]
        self._preview_s = np.vstack([p.pos_s, p.vel_s, p.acc_s, p.zmp_s])
        self._preview_u = np.vstack([p.pos_u, p.vel_u, p.acc_u, p.zmp_u])
        self._step_box = {}
        for side in ('left', 'right'):
            b = fs.step_bounds(side, params)
            self._step_box[side] = (b.forward, b.lateral)
        self._by_weight = {}
        self.C = np.zeros((self.n_in, self.n_var))
        self._C_zmp = self.C[:ROWS * n].reshape(ROWS * n, 2, n + m)
        self.lo = np.zeros(self.n_in)
        self.hi = np.zeros(self.n_in)
        self.qp = None
        self._qp_H = None
        self._prev = None
        self._dual_decimals = max(0, math.ceil(-math.log10(params.qp_eps_abs)))
        self._z_store = np.zeros(self.n_in + 1)      # duals and the zero of shift_map
        self._iterations = 0
        self.timing = {'proxsuite_s': 0.0, 'polish_s': 0.0}
        self.retries = 0
        self.last_retried = False
        self.last_iterations = 0
        self.last_status = None
        self.last_x = None

    def _weight_terms(self, walking: bool, W: np.ndarray) -> tuple:
        """
        Return the parts of eq. (2) fixed by the support phase (centre weights ``W``).

        ``(H, G, B)``: ``H`` the Hessian (read-only, shared by every QP of this phase;
        decision: only a handful of phases occur, so it is built once each), ``G`` the gradient
        map (see ``__init__``) transposed, ``B`` the ZMP-row coefficients
        ``[[Pzu, -W], [Pzu, -W]]`` per row (x, y) before the normals.
        """
        key = (walking, W.tobytes())
        terms = self._by_weight.get(key)
        if terms is not None:
            return terms
        prm, p = self.params, self.pred
        n, m = self.n, self.m
        gam, eps = prm.gamma, prm.footstep_regularization
        h_uf = -gam * p.zmp_u.T @ W
        h_ff = gam * W.T @ W + eps * np.eye(m)
        q_uu = self.q_uu_walk if walking else self.q_uu
        H = np.zeros((self.n_var, self.n_var))
        for iu, jf in ((self.ix_u, self.ix_f), (self.iy_u, self.iy_f)):
            H[iu, iu] = q_uu
            H[iu, jf] = h_uf
            H[jf, iu] = h_uf.T
            H[jf, jf] = h_ff
        g_foot = np.hstack([-gam * W.T @ p.zmp_s, np.zeros((m, 2 * (self.window - 1) + n)),
                            gam * W.T, gam * W.T, -eps * np.eye(m)])
        G = np.vstack([self._g_jerk[walking], g_foot]).T.copy()
        Wr = W[self.rows_of_sample]
        B = np.hstack([self.zmp_u_rows, -Wr, self.zmp_u_rows, -Wr]).reshape(-1, 2, n + m)
        for arr in (H, G, B):
            arr.flags.writeable = False
        if len(self._by_weight) >= 64:
            self._by_weight.clear()
        terms = self._by_weight[key] = (H, G, B)
        return terms

    def build(self, state: np.ndarray, sched, hist_com=None, hist_ref=None) -> QPProblem:
        """
        Fill H, g, C, l, u for CoM state ``state (3, 2)`` (columns x, y) and ``sched``.

        ``hist_com (L-1, 2)``: CoM at the past samples ``t_(1-L) .. t_(-1)``; ``hist_ref
        (L-1, 2)``: world reference velocities of the past periods ending at ``t_(2-L) .. t_0``
        (both default to standing still at the present CoM).
        """
        n = self.n
        H, G, B = self._weight_terms(sched.walking, sched.centre_weight)
        if hist_com is None:
            hist_com = np.repeat(state[:1], self.window - 1, axis=0)
        if hist_ref is None:
            hist_ref = np.zeros((self.window - 1, 2))
        nominal = sched.nominal
        if nominal is None:
            nominal = np.array([v.foot.xy for v in sched.variables])
        Z = np.concatenate([state, hist_ref, sched.vel_ref, hist_com, sched.centre_known,
                            sched.ref_offset, nominal])
        g = (Z.T @ G).ravel()            # G is stored transposed: (x, y) rows, contiguous
        # ZMP rows: row_lo <= n . (p_i - c_i) <= row_hi (gait.Schedule), p_i = Pzs x + Pzu u.
        # Disabled rows keep their +-INF bounds: the offset is far below INF's float spacing.
        C = self.C
        r = ROWS * n
        np.multiply(B, sched.row_n.reshape(r, 2, 1), out=self._C_zmp)
        dc = self.pred.zmp_s @ state - sched.cons_known
        offset = (sched.row_n @ dc[:, :, None]).ravel()
        np.subtract(sched.row_lo.ravel(), offset, out=self.lo[:r])
        np.subtract(sched.row_hi.ravel(), offset, out=self.hi[:r])
        # Footstep rows: box of each footstep in its previous foot's frame.
        C[r:] = 0.0
        lo, hi = self.lo, self.hi
        col_x, col_y = n, 2 * n + self.m
        for j, land in enumerate(sched.variables):
            prev = land.prev
            c, s = math.cos(prev.yaw), math.sin(prev.yaw)
            (f_lo, f_hi), (l_lo, l_hi) = self._step_box[land.foot.side]
            row = r + 2 * j
            C[row, col_x + j] = c       # forward: (c, s) . (f_j - f_prev)
            C[row, col_y + j] = s
            C[row + 1, col_x + j] = -s  # lateral: (-s, c) . (f_j - f_prev)
            C[row + 1, col_y + j] = c
            if prev.var >= 0:
                C[row, col_x + prev.var] = -c
                C[row, col_y + prev.var] = -s
                C[row + 1, col_x + prev.var] = s
                C[row + 1, col_y + prev.var] = -c
                forward = lateral = 0.0
            else:
                x, y = prev.xy[0], prev.xy[1]
                forward, lateral = c * x + s * y, -s * x + c * y
            lo[row], hi[row] = f_lo + forward, f_hi + forward
            lo[row + 1], hi[row + 1] = l_lo + lateral, l_hi + lateral
        return QPProblem(H, g, C, self.lo, self.hi)

    def solve(self, problem: QPProblem, sched=None, k_now: int = 0):
        """
        Solve with the warm-started ProxSuite instance; return ``(x (n_var,), ok)``.

        Warm start (decision): the previous solution shifted by one sample (jerks, ZMP-row
        duals) with the footsteps and their duals matched by (side, landing sample), so
        ProxSuite starts next to the new optimum (the landing samples count from each re-plan
        index ``k_now``). The duals are kept rounded to ``qp_eps_abs`` (decision: ProxSuite
        starts from every row with a non-zero dual as active, one factorisation update each,
        and leaves most inactive rows with a dual of 1e-300 .. 1e-12, which the rounding
        zeroes). Without a previous solution (first call, after a failure) it starts cold.
        ``sched`` and ``k_now`` (the re-plan index) enable the shift.
        """
        if sched is None:
            keys = keys_next = None
        else:
            keys, keys_next = sched.var_keys, sched.var_keys_next
            if keys is None:
                keys = tuple((v.foot.side, v.tick) for v in sched.variables)
                keys_next = tuple((side, tick - 1) for side, tick in keys)
        guess = None
        prev = self._prev
        if keys is not None and prev is not None and prev[3] == k_now - 1:
            nominal = sched.nominal
            if nominal is None:
                nominal = np.array([v.foot.xy for v in sched.variables])
            guess = shift_guess(prev[0], prev[1], prev[2], keys, nominal, self.n, self.m)
        x, ok = self.solve_from(problem, guess)
        # Keys as the next re-plan names them: a landing one sample closer.
        if ok and keys is not None:
            # One buffer: the next guess is taken from it before the next solve overwrites it.
            self.qp.results.z.round(self._dual_decimals, out=self._z_store[:-1])
            self._prev = (x, self._z_store, keys_next, k_now)
        else:
            self._prev = None
        return x, ok

    def solve_from(self, problem: QPProblem, guess=None) -> tuple:
        """
        Solve ``problem`` from ``guess = (x0, z0)`` (or cold); return ``(x, ok)``.

        A warm solve that fails the acceptance test (:meth:`_check`) is retried once cold on
        the same instance (counted in ``retries``, flagged in ``last_retried``). The Hessian is
        passed to ProxSuite only when it is another array than the previous solve's, or a
        writable one (the builder's are read-only and shared per support phase).
        """
        self.timing = {'proxsuite_s': 0.0, 'polish_s': 0.0}
        t0 = time.perf_counter()
        H = problem.H
        if self.qp is None:
            self.qp = make_solver(problem, self.params)
            st = self.qp.settings
            self._qp_tol = (st.eps_abs, st.eps_duality_gap_abs)
        elif H is self._qp_H and not H.flags.writeable:
            self.qp.update(g=problem.g, C=problem.C, l=problem.l, u=problem.u)
        else:
            self.qp.update(H=H, g=problem.g, C=problem.C, l=problem.l, u=problem.u)
        self._qp_H = H
        self.timing['proxsuite_s'] = time.perf_counter() - t0
        x, ok = self._run(problem, guess)
        iterations = self._iterations
        self.last_retried = False
        if not ok and guess is not None:
            self.retries += 1
            self.last_retried = True
            x, ok = self._run(problem, None)
            iterations += self._iterations
        self.last_iterations = iterations
        return x, ok

    def reset_warm_start(self) -> None:
        """Forget the previous solution (the next solve starts cold)."""
        self._prev = None

    def _run(self, problem: QPProblem, guess):
        """One ProxSuite solve from ``guess = (x0, z0)`` or cold; returns ``_check``."""
        qp = self.qp
        t0 = time.perf_counter()
        if guess is None:
            qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.NO_INITIAL_GUESS
            qp.solve()
        else:
            qp.solve(guess[0], None, guess[1])      # ProxSuite's WARM_START
        self.timing['proxsuite_s'] += time.perf_counter() - t0
        return self._check(qp, problem)

    def solve_fallback(self, problem: QPProblem):
        """
        Cold solve with a fresh ProxSuite instance and a looser tolerance; ``(x, ok)``.

        Decision: the iteration limit stays ``qp_max_iter``: 100 000 iterations on a QP with a
        row l > u took 455 s of CPU (1000: 3 s), a stall no control loop can afford.
        """
        qp = make_solver(problem, self.params, eps_abs=max(self.params.qp_eps_abs, 1e-8))
        qp.solve()
        return self._check(qp, problem)

    def _check(self, qp, problem: QPProblem):
        """
        Accept a result only if it is verified optimal to the instance's tolerances.

        ProxSuite must report it solved with primal and dual residuals within ``eps_abs`` and a
        duality gap within ``eps_duality_gap_abs`` (the KKT conditions of eq. (2)'s QP; checked
        here whatever the instance's own stopping test); a NaN anywhere fails every comparison.
        """
        res = qp.results
        info = res.info
        if qp is self.qp:
            eps, gap = self._qp_tol
        else:
            st = qp.settings
            eps, gap = st.eps_abs, st.eps_duality_gap_abs
        status = self.last_status = info.status
        self._iterations = info.iter
        x = res.x.copy()                   # ProxSuite's arrays are views of its workspace
        ok = (status == _SOLVED and info.pri_res <= eps and info.dua_res <= eps
              and abs(info.duality_gap) <= gap)
        if ok and self.params.qp_polish:
            t0 = time.perf_counter()
            x = polish(problem, x, res.z)
            self.timing['polish_s'] = self.timing.get('polish_s', 0.0) + time.perf_counter() - t0
        if ok:
            self.last_x = x
        return x, ok

    def split(self, x: np.ndarray) -> tuple:
        """Return ``(jerk (N, 2), footsteps (m, 2))`` from a decision vector."""
        jerk = np.stack([x[self.ix_u], x[self.iy_u]], 1)
        feet = np.stack([x[self.ix_f], x[self.iy_f]], 1)
        return jerk, feet

    def preview(self, state: np.ndarray, jerk: np.ndarray) -> dict:
        """Previewed CoM position/velocity/acceleration and ZMP (each (N, 2)) for ``jerk``."""
        n = self.n
        out = self._preview_s @ state + self._preview_u @ jerk
        return {'com_pos': out[:n], 'com_vel': out[n:2 * n], 'com_acc': out[2 * n:3 * n],
                'zmp': out[3 * n:]}
