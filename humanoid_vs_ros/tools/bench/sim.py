"""
``hvs-bench sim``: MuJoCo physics and rendering real-time factors of the simulated NAO.

Measures (wall-clock, this machine): the physics real-time factor (dynamic mode, standing, pure
``mj_step``), the real-time factor of dynamic walking (scripted plan through the whole-body IK at
100 Hz, no rendering), ms per head-camera RGB frame (640 x 480) and per depth frame (320 x 240),
and the real-time factor of dynamic walking while rendering the head camera RGB + depth at 12 Hz
and at 30 Hz. Targets: physics RTF >= 20; walking with 12 Hz RGB + depth RTF >= 5.

The machine is shared: besides the wall-clock RTF each run also reports ``*_cpu`` figures from
this process's CPU time (all its threads), which do not depend on what else is running.
"""

import argparse
import dataclasses
import json
import os
import sys
import time

from humanoid_vs_ros.robot import model as robot_model
from humanoid_vs_ros.sim import scene as scene_mod
from humanoid_vs_ros.sim.executor import WalkingExecutor
from humanoid_vs_ros.sim.simulator import RobotSim
from humanoid_vs_ros.testing import scripted_walk as sw


def _walk_plan(seconds: float) -> sw.ScriptedWalk:
    """Return a forward/turning plan lasting about ``seconds``."""
    g = sw.GaitParams(t_start=0.5, t_end=0.5)
    walk_s = max(1.0, seconds - 1.5)
    return sw.ScriptedWalk(sw.footsteps_from_velocity(
        [(walk_s / 2, 0.1, 0.0, 0.0), (walk_s / 2, 0.05, 0.0, 0.1)], g), g)


def physics_rtf(seconds: float) -> float:
    """Return the (wall, CPU) RTF of pure physics stepping (standing under the servos)."""
    sim = RobotSim('empty')
    n = int(seconds / sim.timestep)
    t0, c0 = time.perf_counter(), time.process_time()
    sim.step(n)
    return (n * sim.timestep / (time.perf_counter() - t0),
            n * sim.timestep / (time.process_time() - c0))


def _scene() -> scene_mod.SceneConfig:
    """Return the eye-in-hand scene (poster on a wall) without its obstacle (not in the path)."""
    return dataclasses.replace(scene_mod.load_scene('eye_in_hand'), obstacles=())


def walking_rtf(seconds: float, camera_rate: float = 0.0, mode: str = 'dynamic') -> dict:
    """Return RTF of walking (``mode``), rendering RGB + depth at ``camera_rate`` Hz (0: none)."""
    sim = RobotSim(_scene())
    ex = WalkingExecutor(sim, mode)
    plan = _walk_plan(seconds)
    if camera_rate > 0:
        sim.warmup()
    next_frame = 0.0
    frames = 0
    fell = False
    t0, c0 = time.perf_counter(), time.process_time()
    for s in plan.samples():
        ex.step(s)
        if camera_rate > 0 and sim.time >= next_frame - 1e-9:
            sim.render_rgb(robot_model.CAMERA_TOP)
            sim.render_depth(robot_model.CAMERA_DEPTH)
            frames += 1
            next_frame += 1.0 / camera_rate
        fell = fell or sim.torso_pose()[2, 3] < 0.2
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    sim.close()
    return {'rtf': sim.time / wall, 'rtf_cpu': sim.time / cpu, 'sim_s': sim.time,
            'frames': frames, 'fell': bool(fell)}


def frame_ms(n: int = 50) -> dict:
    """Return mean ms per RGB frame (head camera) and per depth frame (RGB-D camera)."""
    sim = RobotSim(_scene())
    out = {}
    for key, fn in (('rgb_ms', lambda: sim.render_rgb(robot_model.CAMERA_TOP)),
                    ('depth_ms', lambda: sim.render_depth(robot_model.CAMERA_DEPTH)),
                    ('fixed_rgb_ms', lambda: sim.render_rgb('FixedTop'))):
        fn()
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(n):
            fn()
        out[key] = (time.perf_counter() - t0) / n * 1e3
        out[key.replace('_ms', '_cpu_ms')] = (time.process_time() - c0) / n * 1e3
    sim.close()
    return out


def main(argv=None) -> int:
    """Run the benchmark; print a table and optionally write JSON."""
    parser = argparse.ArgumentParser(prog='hvs-bench sim', description=__doc__)
    parser.add_argument('--seconds', type=float, default=10.0, help='simulated seconds per run')
    parser.add_argument('--frames', type=int, default=50, help='frames per rendering timing')
    parser.add_argument('--json', metavar='FILE', help='write the results to FILE as JSON')
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    res = {'load_average_1min': os.getloadavg()[0]}
    res['physics_rtf'], res['physics_rtf_cpu'] = physics_rtf(args.seconds)
    res.update(frame_ms(args.frames))
    r = walking_rtf(args.seconds)
    res['walking_rtf'], res['walking_rtf_cpu'] = r['rtf'], r['rtf_cpu']
    r = walking_rtf(args.seconds, mode='kinematic')
    res['kinematic_walking_rtf'], res['kinematic_walking_rtf_cpu'] = r['rtf'], r['rtf_cpu']
    for rate in (12.0, 30.0):
        r = walking_rtf(args.seconds, rate)
        res[f'walking_rgbd_{int(rate)}hz_rtf'] = r['rtf']
        res[f'walking_rgbd_{int(rate)}hz_rtf_cpu'] = r['rtf_cpu']
        res[f'walking_rgbd_{int(rate)}hz_fell'] = r['fell']
    res['load_average_1min_end'] = os.getloadavg()[0]
    targets = {'physics_rtf': 20.0, 'walking_rgbd_12hz_rtf': 5.0, 'physics_rtf_cpu': 20.0,
               'walking_rgbd_12hz_rtf_cpu': 5.0}
    for k, v in res.items():
        tgt = f'  (target >= {targets[k]:g})' if k in targets else ''
        print(f'{k:28s} {v:10.2f}{tgt}' if not isinstance(v, bool) else f'{k:28s} {v}')
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as f:
            json.dump(res, f, indent=2)
    return 0


if __name__ == '__main__':
    sys.exit(main())
