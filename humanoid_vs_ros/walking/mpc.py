"""
Herdt-style linear MPC (paper eq. (2)) as one dense QP per re-plan, solved with ProxSuite.

Decision vector (eq. (2)): ``u_bar = [u_x (N), x_f (m), u_y (N), y_f (m)]``: CoM jerks over the
horizon and the positions of the m previewed footsteps. Cost:
``alpha/2 |u|^2 + beta/2 |v - v_ref|^2 + gamma/2 |p - p_ref|^2 + eps/2 |f - f_nominal|^2`` with
``p_ref`` the support-region centre (selection of eq. (2): known feet and variable footsteps).
The small ``eps`` term (decision) makes the solution unique when a footstep is not yet seen by
any ZMP sample. x and y costs are decoupled and share the Hessian block; the blocks
``alpha I + beta P'P + gamma Pzu'Pzu`` are built once.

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
"""

from dataclasses import dataclass
import math
import time

from humanoid_vs_ros.walking import footsteps as fs
from humanoid_vs_ros.walking.gait import INF, ROWS
from humanoid_vs_ros.walking.lipm import prediction_matrices
import numpy as np
import proxsuite
from scipy.linalg import lapack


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


def make_solver(problem: QPProblem, eps_abs: float, max_iter: int, warm: bool):
    """Create and initialise a ProxSuite dense QP for ``problem``'s dimensions."""
    n, n_in = problem.H.shape[0], problem.C.shape[0]
    qp = proxsuite.proxqp.dense.QP(n, 0, n_in)
    qp.settings.eps_abs = eps_abs
    qp.settings.eps_rel = 0.0
    qp.settings.max_iter = max_iter
    qp.settings.verbose = False
    # The QP is feasible by construction; warm starts from a previous problem whose row meaning
    # shifted by one sample can trip ProxSuite's early infeasibility test, so make it strict.
    qp.settings.eps_primal_inf = 1e-14
    qp.settings.initial_guess = (
        proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT if warm
        else proxsuite.proxqp.InitialGuess.NO_INITIAL_GUESS)
    qp.init(problem.H, problem.g, None, None, problem.C, problem.l, problem.u)
    return qp


def variable_keys(sched, k_now: int) -> list:
    """Identify each footstep variable by ``(side, absolute landing sample)``."""
    return [(v.foot.side, k_now + v.tick) for v in sched.variables]


def shift_guess(x_prev, z_prev, keys_prev, keys, nominal, n: int, m: int) -> tuple:
    """
    Shift the previous primal/dual solution by one sample for a warm start.

    Jerks and the ZMP-row duals move one sample earlier (the last sample repeats the jerk and
    has zero duals); footstep coordinates and their row duals follow their ``keys``; new
    footsteps start at ``nominal (m, 2)`` with zero duals. Returns ``(x0, z0)``.
    """
    x0 = np.empty_like(x_prev)
    z0 = np.zeros_like(z_prev)
    x0[:n - 1] = x_prev[1:n]
    x0[n - 1] = x_prev[n - 1]
    y = n + m
    x0[y:y + n - 1] = x_prev[y + 1:y + n]
    x0[y + n - 1] = x_prev[y + n - 1]
    z0[:ROWS * (n - 1)] = z_prev[ROWS:ROWS * n]
    for j, key in enumerate(keys):
        try:
            i = keys_prev.index(key)
        except ValueError:
            x0[n + j], x0[y + n + j] = nominal[j]
            continue
        x0[n + j], x0[y + n + j] = x_prev[n + i], x_prev[y + n + i]
        new, old = ROWS * n + 2 * j, ROWS * n + 2 * i
        z0[new:new + 2] = z_prev[old:old + 2]
    return x0, z0


def polish(problem: QPProblem, x: np.ndarray, z: np.ndarray, tol: float = 1e-9,
           block_inverse=None) -> tuple:
    """
    Refine ``x`` by solving the KKT system of the active set that ProxSuite identified.

    Rows with a non-negligible dual ``z`` are held at the bound the dual's sign selects (upper
    for ``z > 0``). The equality-constrained QP on them is solved in range space,
    ``(A H^-1 A') lam = -b - A H^-1 g``, ``x = -H^-1 (g + A' lam)`` (H is positive definite):
    a k x k solve for k active rows instead of the (n + k) KKT system. The rows whose
    multipliers come out with the wrong sign are released, else the violated rows are added,
    and the system solved again (up to ten times). ``block_inverse (n/2, n/2)``: the inverse
    of ``Q`` when ``H = blockdiag(Q, Q)`` (the x/y-decoupled Hessian of :class:`HerdtQP`);
    without it ``H`` is inverted whole.

    Returns ``(x_refined, z_refined, True)`` if the refined point is stationary, feasible and
    on its active bounds (within ``tol``) with all multipliers of the right sign: then it is
    the exact optimum (the KKT conditions hold) whatever the accuracy of ProxSuite's ``x`` or
    of ``block_inverse``, and ``z_refined (n_in,)`` its multipliers (ProxSuite's sign:
    positive at an upper bound). Otherwise (or if H is not positive definite) returns
    ``(x, z, False)``. This removes the ``eps_abs / lambda_min(H)`` error of a first-order
    solution in the weakly curved directions (late jerks) at the cost of one small dense
    solve, so ProxSuite may stop at a loose tolerance.
    """
    C, lo, hi, g = problem.C, problem.l, problem.u, problem.g
    n = x.shape[0]
    if block_inverse is None:
        h, Hi = n, spd_inverse(problem.H)
    else:
        h, Hi = n // 2, block_inverse
    if Hi is None:
        return x, z, False
    blocks = n // h
    Hi_g = (g.reshape(blocks, h) @ Hi).ravel()
    g_scale = float(np.max(np.abs(g)))
    az = np.abs(z)
    scale = max(1.0, float(az.max())) if z.size else 1.0
    rows = np.flatnonzero(az > 1e-7 * scale)
    sign = np.where(z > 0.0, 1.0, -1.0)         # +1: held at the upper bound
    bound = np.where(z > 0.0, hi, lo)
    for _ in range(10):     # active-set corrections: release wrong signs, add violations
        k = rows.shape[0]
        A = C[rows]
        AHi = (A.reshape(blocks * k, h) @ Hi).reshape(k, n)      # A H^-1
        b = bound[rows]
        if k:
            _, lam, info = lapack.dposv(AHi @ A.T, -b - A @ Hi_g)
            if info != 0:
                return x, z, False
            wrong = lam * sign[rows] < -1e-12 * scale
            if wrong.any():
                rows = rows[~wrong]
                continue
            xp = -Hi_g - lam @ AHi
        else:
            lam, xp = np.zeros(0), -Hi_g
        cxp = C @ xp
        viol = np.maximum(cxp - hi, lo - cxp)
        add = viol > tol
        if not add.any():
            # Stationarity is checked whatever Hi was used; a NaN anywhere in xp fails it.
            stationarity = problem.H @ xp + g + A.T @ lam
            if (float(np.max(np.abs(stationarity))) <= 1e-8 * max(1.0, g_scale)
                    and (k == 0 or float(np.max(np.abs(cxp[rows] - b))) <= tol)):
                zp = np.zeros_like(z)
                zp[rows] = lam
                return xp, zp, True
            return x, z, False
        add[rows] = False
        new = np.flatnonzero(add)
        if new.size == 0:
            return x, z, False
        above = cxp[new] > hi[new]               # hold the violated rows at their bounds
        sign[new] = np.where(above, 1.0, -1.0)
        bound[new] = np.where(above, hi[new], lo[new])
        rows = np.concatenate((rows, new))
    return x, z, False


def spd_inverse(M: np.ndarray):
    """Inverse of a symmetric positive definite matrix (LAPACK dposv), or None if it is not."""
    _, inverse, info = lapack.dposv(M, np.eye(M.shape[0]))
    return inverse if info == 0 else None


class HerdtQP:
    """Builds the QP of eq. (2) from a gait schedule and solves it with warm-started ProxSuite."""

    def __init__(self, params):
        """Precompute the prediction matrices and the constant Hessian blocks."""
        self.params = params
        n, m = params.horizon, params.n_footsteps
        self.n, self.m = n, m
        self.pred = prediction_matrices(params.sampling_period, n, params.com_height,
                                        params.gravity)
        p = self.pred
        # Gait-cycle averaged velocity while walking: (c_i - c_(i-L)) / (L T); c_(i-L) is a
        # future sample (rows i > L), the present CoM (i = L) or a past one (i < L, history).
        L = params.n_velocity_window
        self.window = L
        D = np.eye(n)
        now = np.zeros((n, 3))
        for r in range(n):
            if r - L >= 0:
                D[r, r - L] = -1.0
            elif r - L == -1:
                now[r, 0] = 1.0
        self.avg_u = D @ p.pos_u / (L * params.sampling_period)
        self.avg_s = (D @ p.pos_s - now) / (L * params.sampling_period)
        self.hist_rows = np.arange(n) < L - 1      # rows whose window starts in the past
        # Gradient of the walking velocity term, linear in the stacked sequence
        # [hist_ref (L-1); vel_ref (N); hist_com (L-1)]: window means of the reference
        # (Sw) and the past CoM samples c_(i-L) of the rows i < L - 1 (Ph).
        Sw = np.zeros((n, L - 1 + n))
        for r in range(n):
            Sw[r, r:r + L] = 1.0 / L
        Ph = np.zeros((n, L - 1))
        past = np.flatnonzero(self.hist_rows)
        Ph[past, past] = 1.0 / (L * params.sampling_period)
        self.g_walk_seq = params.beta * self.avg_u.T @ np.hstack([Sw, Ph])
        self.g_walk_state = params.beta * self.avg_u.T @ self.avg_s
        self.g_zmp = params.gamma * p.zmp_u.T
        self.g_vel = params.beta * p.vel_u.T
        self._h_cache = {}
        self._built_inverse = None
        self._stacked = None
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
        self.H = np.zeros((self.n_var, self.n_var))
        self.g = np.zeros(self.n_var)
        self.C = np.zeros((self.n_in, self.n_var))
        self.lo = np.zeros(self.n_in)
        self.hi = np.zeros(self.n_in)
        self.rows_of_sample = np.repeat(np.arange(n), ROWS)
        self.zmp_u_rows = p.zmp_u[self.rows_of_sample]
        self.qp = None
        self._prev = None
        self.timing = {'proxsuite_s': 0.0, 'polish_s': 0.0}
        self.retries = 0
        self.resolves = 0
        self.last_status = None
        self.last_x = None
        self.last_z = None

    def _hessian(self, W: np.ndarray, walking: bool) -> np.ndarray:
        """
        Hessian for the centre weights ``W (N, m)``; only its footstep blocks depend on W.

        The weights take few distinct values (they follow the gait phase, not the feet), so
        the matrices are cached by ``(walking, W)`` (read-only; :meth:`build` copies one into
        the problem's buffer), with the inverse of their x/y block for the polish.
        """
        key = (walking, W.tobytes())
        hit = self._h_cache.get(key)
        if hit is not None:
            self._built_inverse = hit[1]
            return hit[0]
        gam, eps = self.params.gamma, self.params.footstep_regularization
        h_uf = -gam * self.pred.zmp_u.T @ W
        h_ff = gam * W.T @ W + eps * np.eye(self.m)
        H = np.zeros((self.n_var, self.n_var))
        q_uu = self.q_uu_walk if walking else self.q_uu
        for iu, jf in ((self.ix_u, self.ix_f), (self.iy_u, self.iy_f)):
            H[iu, iu] = q_uu
            H[iu, jf] = h_uf
            H[jf, iu] = h_uf.T
            H[jf, jf] = h_ff
        H.flags.writeable = False
        half = self.n + self.m
        inverse = spd_inverse(H[:half, :half])
        if len(self._h_cache) >= 256:
            self._h_cache.clear()
        self._h_cache[key] = (H, inverse)
        self._built_inverse = inverse
        return H

    def build(self, state: np.ndarray, sched, hist_com=None, hist_ref=None) -> QPProblem:
        """
        Fill H, g, C, l, u for CoM state ``state (3, 2)`` (columns x, y) and ``sched``.

        ``hist_com (L-1, 2)``: CoM at the past samples ``t_(1-L) .. t_(-1)``; ``hist_ref
        (L-1, 2)``: world reference velocities of the past periods ending at ``t_(2-L) .. t_0``
        (both default to standing still at the present CoM).
        """
        prm, p = self.params, self.pred
        n, m = self.n, self.m
        gam, eps = prm.gamma, prm.footstep_regularization
        W = sched.centre_weight
        H = self.H
        np.copyto(H, self._hessian(W, bool(sched.walking)))
        # Gradient.
        zs = p.zmp_s @ state            # (N, 2) free ZMP response
        nominal = np.array([v.foot.xy for v in sched.variables])  # (m, 2)
        dz = zs - (sched.centre_known + sched.ref_offset)
        if sched.walking:
            L = self.window
            if hist_com is None:
                hist_com = np.repeat(state[:1], L - 1, axis=0)
            if hist_ref is None:
                hist_ref = np.zeros((L - 1, 2))
            seq = np.vstack([hist_ref, sched.vel_ref, hist_com])
            gu = self.g_walk_state @ state - self.g_walk_seq @ seq + self.g_zmp @ dz
        else:
            gu = self.g_vel @ (p.vel_s @ state - sched.vel_ref) + self.g_zmp @ dz
        gf = -gam * W.T @ dz - eps * nominal
        g = self.g
        g[self.ix_u], g[self.iy_u] = gu[:, 0], gu[:, 1]
        g[self.ix_f], g[self.iy_f] = gf[:, 0], gf[:, 1]
        # ZMP rows: row_lo <= n . (p_i - c_i) <= row_hi (gait.Schedule).
        nx = sched.row_n[:, :, 0].ravel()
        ny = sched.row_n[:, :, 1].ravel()
        idx = self.rows_of_sample
        C = self.C
        r = slice(0, ROWS * n)
        Wr = W[idx]
        C[r, self.ix_u] = nx[:, None] * self.zmp_u_rows
        C[r, self.iy_u] = ny[:, None] * self.zmp_u_rows
        C[r, self.ix_f] = -nx[:, None] * Wr
        C[r, self.iy_f] = -ny[:, None] * Wr
        dc = zs - sched.cons_known
        offset = nx * dc[idx, 0] + ny * dc[idx, 1]
        self.lo[r] = np.maximum(sched.row_lo.ravel() - offset, -INF)
        self.hi[r] = np.minimum(sched.row_hi.ravel() - offset, INF)
        # Footstep rows: box of each footstep in its previous foot's frame.
        C[ROWS * n:, :] = 0.0
        for j, land in enumerate(sched.variables):
            prev = land.prev
            c, s = math.cos(prev.yaw), math.sin(prev.yaw)
            b = fs.step_bounds(land.foot.side, prm)
            for q, (ax, ay, bounds) in enumerate(((c, s, b.forward), (-s, c, b.lateral))):
                row = ROWS * n + 2 * j + q
                C[row, n + j] = ax
                C[row, 2 * n + m + j] = ay
                if prev.var >= 0:
                    C[row, n + prev.var] -= ax
                    C[row, 2 * n + m + prev.var] -= ay
                    shift = 0.0
                else:
                    shift = ax * prev.xy[0] + ay * prev.xy[1]
                self.lo[row] = bounds[0] + shift
                self.hi[row] = bounds[1] + shift
        return QPProblem(H, g, C, self.lo, self.hi)

    def solve(self, problem: QPProblem, sched=None, k_now: int = 0):
        """
        Solve with the warm-started ProxSuite instance; return ``(x (n_var,), ok)``.

        Warm start (decision): the previous solution shifted by one sample (jerks, ZMP-row
        duals) with the footsteps and their duals matched by (side, landing sample), so
        ProxSuite starts next to the new optimum. Without a previous solution (first call, after
        a failure) it starts cold. A failed solve is retried once cold on the same instance
        (counted in ``retries``). ``sched`` and ``k_now`` (the re-plan index) enable the shift.
        """
        prm = self.params
        self.timing = {'proxsuite_s': 0.0, 'polish_s': 0.0}
        keys = None if sched is None else variable_keys(sched, k_now)
        t0 = time.perf_counter()
        if self.qp is None:
            self.qp = make_solver(problem, prm.qp_eps_abs, prm.qp_max_iter, warm=True)
        else:
            self.qp.update(H=problem.H, g=problem.g, C=problem.C, l=problem.l, u=problem.u)
        self.timing['proxsuite_s'] += time.perf_counter() - t0
        guess = None
        if keys is not None and self._prev is not None and self._prev[3] == k_now - 1:
            x_prev, z_prev, keys_prev, _ = self._prev
            nominal = np.array([v.foot.xy for v in sched.variables])
            guess = shift_guess(x_prev, z_prev, keys_prev, keys, nominal, self.n, self.m)
        x, ok = self._run(problem, guess)
        if not ok:
            self.retries += 1
            x, ok = self._run(problem, None)
        self._prev = (x.copy(), self.last_z, keys, k_now) if (
            ok and keys is not None) else None
        return x, ok

    def reset_warm_start(self) -> None:
        """Forget the previous solution (the next solve starts cold)."""
        self._prev = None

    def _run(self, problem: QPProblem, guess):
        """One ProxSuite solve from ``guess = (x0, z0)`` or cold; returns ``_check``."""
        IG = proxsuite.proxqp.InitialGuess
        t0 = time.perf_counter()
        if guess is None:
            # A cold start is far from the optimum: a loose tolerance would leave the duals,
            # hence the active set, too rough for the polish. Solve it tight at once.
            loose = self.qp.settings.eps_abs
            self.qp.settings.eps_abs = min(loose, self.params.qp_eps_abs_resolve)
            self.qp.settings.initial_guess = IG.NO_INITIAL_GUESS
            self.qp.solve()
            self.qp.settings.eps_abs = loose
        else:
            # Written into the results and solved "with the previous result": unlike
            # WARM_START it also keeps the previous (small) proximal parameters mu, rho, so the
            # shifted guess converges in fewer iterations.
            self.qp.results.x[:] = guess[0]
            self.qp.results.z[:] = guess[1]
            self.qp.settings.initial_guess = IG.WARM_START_WITH_PREVIOUS_RESULT
            self.qp.solve()
        self.timing['proxsuite_s'] += time.perf_counter() - t0
        return self._check(self.qp, problem)

    def solve_fallback(self, problem: QPProblem):
        """Cold solve with a fresh ProxSuite instance and generous limits; ``(x, ok)``."""
        qp = make_solver(problem, max(self.params.qp_eps_abs_resolve, 1e-8), 100_000, warm=False)
        qp.solve()
        return self._check(qp, problem)

    def _check(self, qp, problem: QPProblem):
        """
        Accept a result only if ProxSuite solved it, it is finite and it is feasible; polish.

        With ``qp_polish``, ProxSuite runs at the loose ``qp_eps_abs`` (enough to find the
        active set) and :func:`polish` returns the exact optimum, whose feasibility it checks
        itself. If the polish cannot certify the point (wrong active set), ProxSuite continues
        from its own result down to ``qp_eps_abs_resolve`` and the polish is tried again
        (counted in ``resolves``); if it still fails, the tight ProxSuite answer is kept if it
        is feasible within 1e-6. ``problem`` must come from :meth:`build` (x/y-decoupled H).
        """
        if not self.params.qp_polish:
            x, ok = self._accept(qp, problem, 1e-6)
            self.last_z = np.array(qp.results.z)
            if ok:
                self.last_x = x
            return x, ok
        t0 = time.perf_counter()
        half = self.n + self.m
        if problem.H is self.H and self._built_inverse is not None:
            block_inverse = self._built_inverse      # cached with the H of the last build
        else:
            block_inverse = spd_inverse(problem.H[:half, :half])
        xp, zp, certified = self._polish_result(qp, problem, block_inverse)
        self.timing['polish_s'] += time.perf_counter() - t0
        tol = max(1e-6, qp.settings.eps_abs)
        if not certified and self.params.qp_eps_abs_resolve < qp.settings.eps_abs:
            self.resolves += 1
            t0 = time.perf_counter()
            loose, qp.settings.eps_abs = qp.settings.eps_abs, self.params.qp_eps_abs_resolve
            guess, ig = qp.settings.initial_guess, proxsuite.proxqp.InitialGuess
            qp.settings.initial_guess = ig.WARM_START_WITH_PREVIOUS_RESULT
            qp.solve()
            qp.settings.eps_abs, qp.settings.initial_guess = loose, guess
            t1 = time.perf_counter()
            self.timing['proxsuite_s'] += t1 - t0
            xp, zp, certified = self._polish_result(qp, problem, block_inverse)
            self.timing['polish_s'] += time.perf_counter() - t1
            tol = 1e-6
        if certified:
            x, ok = xp, True
            self.last_status = qp.results.info.status
        else:
            x, ok = self._accept(qp, problem, tol)
            zp = np.array(qp.results.z)
        self.last_z = zp
        if ok:
            self.last_x = x
        return x, ok

    @staticmethod
    def _polish_result(qp, problem: QPProblem, block_inverse) -> tuple:
        """Polish ProxSuite's current result if it reports SOLVED; ``(x, z, certified)``."""
        res = qp.results
        x, z = np.array(res.x), np.array(res.z)
        if (res.info.status != proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
                or block_inverse is None):
            return x, z, False
        return polish(problem, x, z, block_inverse=block_inverse)

    def _accept(self, qp, problem: QPProblem, tol: float):
        """Return ProxSuite's ``(x, ok)``: solved, finite and feasible within ``tol``."""
        x = np.array(qp.results.x, dtype=float)
        self.last_status = qp.results.info.status
        ok = (qp.results.info.status == proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
              and x.shape == (self.n_var,) and bool(np.all(np.isfinite(x))))
        if ok:
            cx = problem.C @ x
            ok = bool(np.all(cx <= problem.u + tol) and np.all(cx >= problem.l - tol))
        return x, ok

    def split(self, x: np.ndarray) -> tuple:
        """Return ``(jerk (N, 2), footsteps (m, 2))`` from a decision vector."""
        jerk = np.stack([x[self.ix_u], x[self.iy_u]], 1)
        feet = np.stack([x[self.ix_f], x[self.iy_f]], 1)
        return jerk, feet

    def preview(self, state: np.ndarray, jerk: np.ndarray) -> dict:
        """Previewed CoM position/velocity/acceleration and ZMP (each (N, 2)) for ``jerk``."""
        if self._stacked is None:
            p = self.pred
            self._stacked = (np.vstack([p.pos_s, p.vel_s, p.acc_s, p.zmp_s]),
                             np.vstack([p.pos_u, p.vel_u, p.acc_u, p.zmp_u]))
        S, U = self._stacked
        out = S @ state + U @ jerk      # (4N, 2)
        n = self.n
        return {'com_pos': out[:n], 'com_vel': out[n:2 * n], 'com_acc': out[2 * n:3 * n],
                'zmp': out[3 * n:]}
