"""
``hvs-demo``: the control core in closed loop, without ROS or simulation.

Writes the TBG profile of Fig. 5 (h, h_dot, lambda) and the task error of an eye-in-hand camera
driven
by the TBG law (24) from three initial poses, with PBVS (8) and IBVS (11) features computed from
the
homography (10) of a planar target, against the exponential law (7). Prints the numbers.
"""

import argparse
import json
from pathlib import Path
import sys

from humanoid_vs_ros.analysis.metrics import settling_time
from humanoid_vs_ros.core import tbg
from humanoid_vs_ros.core.control_laws import Configuration, exponential_law, tbg_law
from humanoid_vs_ros.core.homography import decompose_homography, homography_from_pose
from humanoid_vs_ros.core.spatial import pose_matrix, se3_exp, theta_u_to_rotation
from humanoid_vs_ros.core.task_functions import (ibvs_error, ibvs_interaction_at_goal,
                                                 metric_translation, pbvs_error,
                                                 pbvs_interaction_matrix)
import numpy as np

N_STAR = np.array([0.0, 0.0, 1.0])  # target plane normal in the target camera frame F*
D_STAR = 1.55                       # target plane distance from F* (m), as in §5.2.2
M_STAR = np.array([0.0, 0.0, 1.0])  # IBVS reference point: image centre of the target view
STARTS = {
    'A': pose_matrix(theta_u_to_rotation([0.0, 0.17, 0.0]), [0.3, 0.0, -1.2]),
    'B': pose_matrix(theta_u_to_rotation([0.0, -0.3, 0.05]), [-0.4, 0.05, -0.9]),
    'C': pose_matrix(theta_u_to_rotation([0.05, 0.45, 0.0]), [0.6, -0.05, -0.6]),
}


def task(T_star_cur: np.ndarray, kind: str):
    """Return (e, L_hat) for the camera pose T_star_cur (pose of F in F*), from the homography."""
    R, t = T_star_cur[:3, :3], T_star_cur[:3, 3]
    n_cur = R.T @ N_STAR
    d_cur = D_STAR - N_STAR @ t
    H = homography_from_pose(R, t, n_cur, d_cur)  # current -> target, eq. (10)
    if kind == 'pbvs':
        dec = decompose_homography(H, normal_prior=n_cur)
        e = pbvs_error(dec.R, metric_translation(dec, D_STAR))
        return e, pbvs_interaction_matrix(dec.R)
    return ibvs_error(H, M_STAR), ibvs_interaction_at_goal(N_STAR / D_STAR, M_STAR)


def simulate(T0: np.ndarray, kind: str, law, t_end: float, dt: float = 0.01) -> np.ndarray:
    """Integrate the camera under ``law(t, e, L_hat) -> nu`` (camera twist); return e(t) (K, 6)."""
    T = T0.copy()
    out = []
    for k in range(int(round(t_end / dt)) + 1):
        e, L_hat = task(T, kind)
        out.append(e)
        T = T @ se3_exp(law(k * dt, e, L_hat) * dt)
    return np.array(out)


def _settling(t: np.ndarray, err_norm: np.ndarray) -> float:
    """2 % settling time of ||e|| (:func:`humanoid_vs_ros.analysis.metrics.settling_time`)."""
    ts = settling_time(t, err_norm)
    return float('nan') if ts is None else ts


def run(out_dir: Path, tf: float = 39.0) -> dict:
    """Run the demo, write PNGs and ``demo.json`` to ``out_dir``, return the numbers."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    p = tbg.TBGParams(t0=0.0, tf=tf, delta=0.001, lambda0=0.01)
    cfg = Configuration.EYE_IN_HAND
    p20 = tbg.TBGParams(t0=0.0, tf=20.0, delta=0.001, lambda0=0.01)
    ts = np.linspace(0.0, 25.0, 2501)
    fig, ax = plt.subplots(3, 1, figsize=(6, 6), sharex=True)
    for a, y, lab in zip(ax, (tbg.h(ts, p20), tbg.h_dot(ts, p20), tbg.gain(ts, p20)),
                         ('h(t) [-]', 'dh/dt [1/s]', 'lambda(t) [1/s]')):
        a.plot(ts, y)
        a.set_ylabel(lab)
        a.grid(True)
    ax[-1].set_xlabel('t [s]')
    fig.suptitle('Fig. 5: TBG profile, tf = 20 s, delta = 0.001, eqs. (22)-(23)')
    fig.tight_layout()
    fig.savefig(out_dir / 'fig5_tbg.png', dpi=100)
    plt.close(fig)

    laws = {
        'tbg': lambda t, e, L: tbg_law(e, L, t, p, cfg),
        'exponential': lambda t, e, L: exponential_law(e, L, 0.1, cfg),
    }
    t_end = tf + 6.0
    dt = 0.01
    t = np.arange(int(round(t_end / dt)) + 1) * dt
    i_tf = int(round(tf / dt))
    results = {}
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for col, kind in enumerate(('pbvs', 'ibvs')):
        for law_name, law in laws.items():
            for name, T0 in STARTS.items():
                e = simulate(T0, kind, law, t_end, dt)
                norm = np.linalg.norm(e, axis=1)
                results[f'{kind}/{law_name}/{name}'] = {
                    'e0_norm': float(norm[0]),
                    'e_tf_over_e0': float(norm[i_tf] / norm[0]),
                    'settling_time_2pct_s': _settling(t, norm),
                }
                style = '-' if law_name == 'tbg' else ':'
                axes[col].semilogy(t, norm / norm[0], style, label=f'{law_name} {name}')
        axes[col].axvline(tf, color='k', lw=0.8)
        axes[col].set_title(f'{kind.upper()} eye-in-hand, TBG tf = {tf:g} s')
        axes[col].set_xlabel('t [s]')
        axes[col].grid(True, which='both')
    axes[0].set_ylabel('||e(t)|| / ||e(0)|| [-]')
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out_dir / 'demo_task_error.png', dpi=100)
    plt.close(fig)
    (out_dir / 'demo.json').write_text(json.dumps(results, indent=2))
    return results


def main(argv=None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(prog='hvs-demo', description=__doc__)
    parser.add_argument('--out', type=Path, default=Path('results/demo'),
                        help='output directory for PNG figures and demo.json')
    parser.add_argument('--tf', type=float, default=39.0, help='TBG convergence time tf (s)')
    args = parser.parse_args(argv)
    results = run(args.out, args.tf)
    print(f'{"run":<26} {"|e0|":>8} {"|e(tf)|/|e0|":>13} {"2% settling [s]":>16}')
    for key, r in results.items():
        print(f'{key:<26} {r["e0_norm"]:8.3f} {r["e_tf_over_e0"]:13.2e} '
              f'{r["settling_time_2pct_s"]:16.2f}')
    print(f'figures: {args.out / "fig5_tbg.png"}, {args.out / "demo_task_error.png"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
