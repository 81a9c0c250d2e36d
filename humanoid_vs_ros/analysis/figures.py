"""
The paper's figures from recorded runs (PNG, matplotlib Agg; axes labelled with units).

``run_figures`` draws one run: Fig. 5 (h, dh/dt, lambda), Fig. 6 (task error), Figs. 8/13 (image
points), Figs. 9/14 (``/cmd_vel`` with h_t), Figs. 10-11/15-16 (frontal and lateral CoP), Figs.
12/17 (path, obstacle, security circle and the depth sensor's field of view).
``comparison_figures`` puts several runs side by side (switching against smooth) and draws Fig. 7
(paths from several starts).
"""

from pathlib import Path

from humanoid_vs_ros.bags.reader import RunRecord
from humanoid_vs_ros.core import tbg
import numpy as np


def _plt():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def _robot_frame_cop(rec: RunRecord):
    """Return (t, frontal, lateral) CoP relative to the base, in the base frame (m)."""
    cop = rec.get('/cop')
    odom = rec.get('/ground_truth/odom')
    x = np.interp(cop.t, odom.t, odom.data[:, 0])
    y = np.interp(cop.t, odom.t, odom.data[:, 1])
    yaw = np.interp(cop.t, odom.t, np.unwrap(odom.data[:, 3]))
    dx, dy = cop.data[:, 0] - x, cop.data[:, 1] - y
    return cop.t, np.cos(yaw) * dx + np.sin(yaw) * dy, -np.sin(yaw) * dx + np.cos(yaw) * dy


def _tbg_profile(rec: RunRecord):
    if rec.has('/vs/tbg'):
        s = rec.get('/vs/tbg')
        return s.t, s.data[:, 0], s.data[:, 1], s.data[:, 2]
    p = rec.config.get('tbg', {})
    params = tbg.TBGParams(**{k: float(p[k]) for k in ('t0', 'tf', 'delta', 'lambda0') if k in p})
    t = np.linspace(params.t0, params.tf * 1.2, 1000)
    return t, tbg.h(t, params), tbg.h_dot(t, params), tbg.gain(t, params)


def draw_tbg(ax3, rec):
    """Fig. 5 on three axes."""
    t, h, hd, lam = _tbg_profile(rec)
    for a, y, lab in zip(ax3, (h, hd, lam), ('h [-]', 'dh/dt [1/s]', 'lambda [1/s]')):
        a.plot(t, y)
        a.set_ylabel(lab)
        a.grid(True)
    ax3[-1].set_xlabel('t [s]')


def draw_task_error(ax, rec):
    """Fig. 6: the six components of e."""
    s = rec.get('/vs/task_error')
    for k, lab in enumerate(('e_v,x', 'e_v,y', 'e_v,z', 'e_w,x', 'e_w,y', 'e_w,z')):
        ax.plot(s.t, s.data[:, k], label=lab)
    ax.set_xlabel('t [s]')
    ax.set_ylabel('task error e [-]')
    ax.legend(fontsize=7, ncol=2)
    ax.grid(True)


def draw_cmd_vel(ax, rec):
    """Figs. 9/14: walking-generator inputs with the transition function h_t."""
    s = rec.get('/cmd_vel')
    ax.plot(s.t, s.data[:, 0], label='v_x [m/s]')
    ax.plot(s.t, s.data[:, 1], label='v_y [m/s]')
    ax.plot(s.t, s.data[:, 5], label='w_z [rad/s]')
    if rec.has('/vs/tbg'):
        g = rec.get('/vs/tbg')
        ax2 = ax.twinx()
        ax2.plot(g.t, g.data[:, 3], 'k--', lw=0.8, label='h_t')
        ax2.set_ylabel('h_t [-]')
        ax2.set_ylim(-0.05, 1.05)
    ax.set_xlabel('t [s]')
    ax.set_ylabel('/cmd_vel')
    ax.legend(fontsize=7)
    ax.grid(True)


def draw_cop(ax, rec, component: int):
    """Figs. 10/15 (component 0, frontal) and 11/16 (component 1, lateral)."""
    t, fr, la = _robot_frame_cop(rec)
    ax.plot(t, (fr, la)[component])
    ax.set_xlabel('t [s]')
    ax.set_ylabel(('frontal', 'lateral')[component] + ' CoP, base frame [m]')
    ax.grid(True)


def draw_path(ax, rec, label=None, fov=True):
    """Figs. 7/12/17: ground-truth path, target, obstacles with security circle, sensor FOV."""
    odom = rec.get('/ground_truth/odom')
    ax.plot(odom.data[:, 0], odom.data[:, 1], label=label or 'robot path')
    ax.plot(odom.data[0, 0], odom.data[0, 1], 'go')
    if rec.has('/ground_truth/target'):
        tg = rec.get('/ground_truth/target').data[-1]
        ax.plot(tg[0], tg[1], 'r*', ms=12, label='target pose')
    d_s = float(rec.config.get('security_distance', 0.0) or 0.0)
    for ob in rec.config.get('obstacles', []):
        p = ob['position']
        ax.plot(p[0], p[1], 'ks')
        if d_s > 0:
            ax.add_patch(_plt().Circle((p[0], p[1]), d_s, fill=False, color='k'))
    if fov and rec.config.get('depth_hfov'):
        half = 0.5 * float(rec.config['depth_hfov'])
        rng = float(rec.config.get('depth_max_range', 3.5))
        idx = [0, len(odom.t) - 1]
        if rec.has('/obstacle'):
            idx.insert(1, int(np.searchsorted(odom.t, rec.get('/obstacle').t[-1])))
        for i in idx:
            x, y, _, yaw = odom.data[min(i, len(odom.t) - 1), :4]
            pts = [(x, y)] + [(x + rng * np.cos(yaw + a), y + rng * np.sin(yaw + a))
                              for a in (-half, half)]
            ax.add_patch(_plt().Polygon(pts, closed=True, alpha=0.15, color='c'))
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.set_aspect('equal', adjustable='datalim')
    ax.grid(True)
    ax.legend(fontsize=7)


def draw_image_points(ax, rec, which: int):
    """Figs. 8/13: desired (green) and current (red) image points of one recorded frame."""
    s = rec.get('/vs/correspondences')
    item = np.asarray(s.ragged[which]).reshape(-1, 4)
    ax.plot(item[:, 0], item[:, 1], 'g+', label='desired')
    ax.plot(item[:, 2], item[:, 3], 'rx', label='current')
    ax.set_xlim(0, 640)
    ax.set_ylim(480, 0)
    ax.set_title(f't = {s.t[which]:.1f} s', fontsize=8)
    ax.set_xlabel('u [px]')
    ax.set_ylabel('v [px]')


def run_figures(rec: RunRecord, out_dir, prefix: str = '') -> list:
    """Write every figure that the run's topics allow; return the written paths."""
    plt = _plt()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []

    def save(fig, name):
        path = out_dir / f'{prefix}{name}.png'
        fig.tight_layout()
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)

    fig, ax = plt.subplots(3, 1, figsize=(6, 6), sharex=True)
    draw_tbg(ax, rec)
    save(fig, 'fig05_tbg')
    if rec.has('/vs/task_error'):
        fig, ax = plt.subplots(figsize=(7, 4))
        draw_task_error(ax, rec)
        save(fig, 'fig06_task_error')
    if rec.has('/vs/correspondences'):
        n = len(rec.get('/vs/correspondences').t)
        fig, ax = plt.subplots(1, 3, figsize=(12, 3.5))
        for a, k in zip(ax, (0, n // 2, n - 1)):
            draw_image_points(a, rec, k)
        ax[0].legend(fontsize=7)
        save(fig, 'fig08_image_points')
    if rec.has('/cmd_vel'):
        fig, ax = plt.subplots(figsize=(7, 4))
        draw_cmd_vel(ax, rec)
        save(fig, 'fig09_cmd_vel')
    if rec.has('/cop'):
        for comp, name in ((0, 'fig10_cop_frontal'), (1, 'fig11_cop_lateral')):
            fig, ax = plt.subplots(figsize=(7, 3))
            draw_cop(ax, rec, comp)
            save(fig, name)
    fig, ax = plt.subplots(figsize=(6, 5))
    draw_path(ax, rec)
    save(fig, 'fig12_path')
    return written


def comparison_figures(runs: list, out_dir, name: str = 'comparison') -> list:
    """Side-by-side figures of several (label, RunRecord) runs; Fig. 7 paths on one plot."""
    plt = _plt()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    panels = [('cmd_vel', '/cmd_vel', draw_cmd_vel),
              ('cop_frontal', '/cop', lambda a, r: draw_cop(a, r, 0)),
              ('cop_lateral', '/cop', lambda a, r: draw_cop(a, r, 1)),
              ('path', '/ground_truth/odom', draw_path)]
    for suffix, topic, draw in panels:
        have = [(lab, r) for lab, r in runs if r.has(topic)]
        if not have:
            continue
        fig, ax = plt.subplots(1, len(have), figsize=(6 * len(have), 4), squeeze=False)
        for a, (lab, r) in zip(ax[0], have):
            draw(a, r)
            a.set_title(lab)
        path = out_dir / f'{name}_{suffix}.png'
        fig.tight_layout()
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(path)
    fig, ax = plt.subplots(figsize=(6, 5))
    for lab, r in runs:
        draw_path(ax, r, label=lab, fov=False)
    path = out_dir / f'{name}_fig07_paths.png'
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    written.append(path)
    return written
