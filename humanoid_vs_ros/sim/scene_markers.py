"""
The 3-D scene of a run as display items in the world frame, ROS-free (``/vs/scene`` markers).

A :class:`SceneItem` is one marker: namespace and id, a shape, its pose in the world, size,
colour, and points for lines and triangles. :func:`humanoid_vs_ros.ros.conversions.scene_to_cdr`
encodes items as a ``visualization_msgs/MarkerArray``; :mod:`humanoid_vs_ros.analysis.top_view`
draws them seen from above. Everything is in frame ``world`` (z up), so a viewer needs no tf.

Namespaces (one publisher each):

* the sim bridge, ground truth (:class:`SceneModel`): ``robot`` (every geom of the robot's
  bodies, from the MuJoCo model and state), ``world`` (poster with its texture, wall, obstacles
  and any other fixed geom), ``security_circle`` (d_s of eq. (32) around each true obstacle),
  ``goal`` (the goal base pose), ``com_trail`` and ``zmp_trail`` (the true CoM and the measured
  CoP, the ZMP on flat ground, of :class:`Trails`);
* the walking generator: ``footsteps`` (:func:`footstep_items`, the previewed soles);
* the obstacle detector: ``perceived_obstacle`` (:func:`perceived_obstacle_items`; remembered
  obstacles drawn grey and translucent, seen ones orange).

Decisions: a MuJoCo capsule is a cylinder and two spheres (three ids per geom); the poster's
texture is drawn as coloured triangles of a 32 x 24 grid (enough to recognise it, 4608 vertices).
"""

from dataclasses import dataclass, field
import math

from humanoid_vs_ros.errors import InvalidInputError
from humanoid_vs_ros.sim import texture
import mujoco
import numpy as np

#: Shapes of :class:`SceneItem` (``delete`` removes the marker ``ns``/``id``).
SHAPES = ('arrow', 'box', 'sphere', 'cylinder', 'line_strip', 'line_list', 'points',
          'triangles', 'text', 'delete')
#: Namespaces and their meaning (module docstring).
NAMESPACES = ('robot', 'world', 'security_circle', 'goal', 'com_trail', 'zmp_trail',
              'footsteps', 'perceived_obstacle')
POSTER_GRID = (32, 24)
_EYE = np.eye(4)


@dataclass(frozen=True)
class SceneItem:
    """
    One display item in the world frame.

    ``pose`` (4, 4) T_world_item; ``scale`` (3,) m: full sizes of box / sphere / cylinder (the
    cylinder's axis is the item's z), arrow (length, shaft and head diameter), line width in
    ``scale[0]``; ``rgba`` (4,) in [0, 1]; ``points`` (N, 3) in the item frame for lines, points
    and triangles (three per triangle); ``colors`` (N, 4) per point (optional); ``text``.
    """

    ns: str
    marker_id: int
    shape: str
    pose: np.ndarray = field(default_factory=lambda: np.eye(4))
    scale: tuple = (1.0, 1.0, 1.0)
    rgba: tuple = (1.0, 1.0, 1.0, 1.0)
    points: np.ndarray | None = None
    colors: np.ndarray | None = None
    text: str = ''

    def __post_init__(self):
        """Check the shape (the numbers are checked where they are encoded)."""
        if self.shape not in SHAPES:
            raise InvalidInputError(f'scene item shape {self.shape!r} not in {SHAPES}')

    def world_points(self) -> np.ndarray:
        """Return ``points`` in the world frame (N, 3) (empty if none)."""
        if self.points is None:
            return np.zeros((0, 3))
        T = np.asarray(self.pose, float)
        return np.asarray(self.points, float).reshape(-1, 3) @ T[:3, :3].T + T[:3, 3]


def pose(R=None, p=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Return T (4, 4) of rotation R (3, 3) (identity if None) and position p (3,)."""
    T = _EYE.copy()
    if R is not None:
        T[:3, :3] = R
    T[:3, 3] = p
    return T


def yaw_pose(x: float, y: float, z: float, yaw: float) -> np.ndarray:
    """Return T (4, 4) of a position and a rotation about the world z axis."""
    c, s = math.cos(yaw), math.sin(yaw)
    return pose(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), (x, y, z))


def circle_points(radius: float, n: int = 48, z: float = 0.0) -> np.ndarray:
    """Return a closed circle (n + 1, 3) of ``radius`` about the origin at height z."""
    a = np.linspace(0.0, 2.0 * math.pi, n + 1)
    return np.stack([radius * np.cos(a), radius * np.sin(a), np.full(n + 1, z)], axis=1)


# --- the simulator's ground truth ---------------------------------------------------------

def _geom_items(model, gid: int, ns: str, base_id: int, T: np.ndarray, rgba) -> list:
    """Return the items (<= 3) of one MuJoCo geom at pose T (4, 4); [] for planes and meshes."""
    kind, size = int(model.geom_type[gid]), np.asarray(model.geom_size[gid], float)
    g = mujoco.mjtGeom
    if kind == g.mjGEOM_BOX:
        return [SceneItem(ns, base_id, 'box', T, tuple(2 * size), rgba)]
    if kind == g.mjGEOM_SPHERE:
        return [SceneItem(ns, base_id, 'sphere', T, (2 * size[0],) * 3, rgba)]
    if kind == g.mjGEOM_ELLIPSOID:
        return [SceneItem(ns, base_id, 'sphere', T, tuple(2 * size), rgba)]
    if kind == g.mjGEOM_CYLINDER:
        return [SceneItem(ns, base_id, 'cylinder', T, (2 * size[0], 2 * size[0], 2 * size[1]),
                          rgba)]
    if kind == g.mjGEOM_CAPSULE:
        r, h = size[0], size[1]
        out = [SceneItem(ns, base_id, 'cylinder', T, (2 * r, 2 * r, 2 * h), rgba)]
        for k, sign in ((1, 1.0), (2, -1.0)):
            end = T.copy()
            end[:3, 3] = T[:3, 3] + sign * h * T[:3, 2]
            out.append(SceneItem(ns, base_id + k, 'sphere', end, (2 * r,) * 3, rgba))
        return out
    return []


def _rgba(model, gid: int) -> tuple:
    mat = int(model.geom_matid[gid])
    rgba = model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[gid]
    return tuple(float(v) for v in rgba)


def _geom_pose(data, gid: int) -> np.ndarray:
    return pose(np.asarray(data.geom_xmat[gid], float).reshape(3, 3), data.geom_xpos[gid])


class SceneModel:
    """
    The ground-truth scene of a :class:`~humanoid_vs_ros.sim.simulator.RobotSim` (module doc).

    ``security_distance`` d_s (m) of the circles around the true obstacles (0: none);
    ``goal`` the goal base pose (x, y, yaw) (None: no goal drawn).
    """

    def __init__(self, sim, security_distance: float = 0.0, goal=None) -> None:
        """Sort the model's geoms into the robot's (moving) and the world's (fixed)."""
        m = sim.model
        self.sim = sim
        torso = sim.torso_id
        self.robot_geoms = [g for g in range(m.ngeom)
                            if int(m.body_rootid[m.geom_bodyid[g]]) == torso]
        self.world_geoms = [g for g in range(m.ngeom)
                            if int(m.body_rootid[m.geom_bodyid[g]]) != torso
                            and int(m.geom_type[g]) != mujoco.mjtGeom.mjGEOM_PLANE]
        self._robot_rgba = {g: _rgba(m, g) for g in self.robot_geoms}
        self.security_distance = float(security_distance)
        self.goal = None if goal is None else tuple(float(v) for v in goal)
        self._static = self._static_items()

    def robot_items(self) -> list:
        """Return the robot's geoms at the current state (ids 3 * geom index + 0..2)."""
        m, d = self.sim.model, self.sim.data
        out = []
        for g in self.robot_geoms:
            out += _geom_items(m, g, 'robot', 3 * g, _geom_pose(d, g), self._robot_rgba[g])
        return out

    def static_items(self) -> list:
        """Return the fixed world: geoms, the poster's texture, security circles and the goal."""
        return list(self._static)

    def _static_items(self) -> list:
        m, d = self.sim.model, self.sim.data
        out = []
        for g in self.world_geoms:
            out += _geom_items(m, g, 'world', 3 * g, _geom_pose(d, g), _rgba(m, g))
        scene = self.sim.scene
        if scene.poster is not None:
            out.append(poster_item(scene.poster, 3 * m.ngeom))
        for i, o in enumerate(scene.obstacles):
            if self.security_distance > 0:
                out.append(SceneItem('security_circle', i, 'line_strip', pose(p=(o.x, o.y, 0.0)),
                                     (0.01, 0.0, 0.0), (1.0, 0.55, 0.0, 1.0),
                                     circle_points(self.security_distance, z=0.005)))
        if self.goal is not None:
            gx, gy, gyaw = self.goal
            T = yaw_pose(gx, gy, 0.01, gyaw)
            out.append(SceneItem('goal', 0, 'arrow', T, (0.25, 0.03, 0.06), (0.1, 0.8, 0.2, 1.0)))
            out.append(SceneItem('goal', 1, 'line_strip', T, (0.008, 0.0, 0.0),
                                 (0.1, 0.8, 0.2, 1.0), circle_points(0.08, z=0.0)))
            out.append(SceneItem('goal', 2, 'text', yaw_pose(gx, gy, 0.45, 0.0),
                                 (0.0, 0.0, 0.08), (0.1, 0.8, 0.2, 1.0), text='goal'))
        return out


def poster_item(poster, item_id: int) -> SceneItem:
    """
    Return the poster's texture as triangles on its face, coarsened to :data:`POSTER_GRID`.

    The texture is :func:`humanoid_vs_ros.sim.texture.poster` (what MuJoCo renders), mapped as
    on the model's box: image column u along the poster's right axis, row v downwards.
    """
    nx, ny = POSTER_GRID
    img = texture.poster(seed=poster.seed)
    h, w = img.shape[:2]
    cells = img[:h - h % ny, :w - w % nx].reshape(ny, h // ny, nx, w // nx, 3).mean(axis=(1, 3))
    c, R = poster.frame()
    xs = np.linspace(-poster.width / 2, poster.width / 2, nx + 1)
    ys = np.linspace(poster.height / 2, -poster.height / 2, ny + 1)
    pts, cols = [], []
    for i in range(ny):
        for j in range(nx):
            a, b = (xs[j], ys[i]), (xs[j + 1], ys[i])
            cc, d = (xs[j + 1], ys[i + 1]), (xs[j], ys[i + 1])
            pts += [a, d, b, b, d, cc]
            cols += [tuple(cells[i, j] / 255.0) + (1.0,)] * 6
    pts = np.array([(x, y, 0.002) for x, y in pts])
    return SceneItem('world', item_id, 'triangles', pose(R, c), (1.0, 1.0, 1.0),
                     (1.0, 1.0, 1.0, 1.0), pts, np.array(cols))


class Trails:
    """
    The CoM and ZMP trails (ground truth), one point per scene frame.

    ``max_points`` bounds each trail; beyond it every other point is dropped (the trail keeps
    its whole length at half the resolution).
    """

    def __init__(self, max_points: int = 2000) -> None:
        """Start empty."""
        self.max_points = int(max_points)
        # each trail: its points in a buffer (max_points + 1, 3) and how many there are
        self._points = {k: np.empty((self.max_points + 1, 3)) for k in ('com', 'zmp')}
        self._n = {'com': 0, 'zmp': 0}

    @property
    def com(self) -> np.ndarray:
        """Return the CoM trail (N, 3) (m)."""
        return self._points['com'][:self._n['com']]

    @property
    def zmp(self) -> np.ndarray:
        """Return the ZMP trail (N, 3) (m), 3 mm above the floor."""
        return self._points['zmp'][:self._n['zmp']]

    def add(self, com: np.ndarray, zmp_xy: np.ndarray | None) -> None:
        """Append the CoM (3,) and, when in contact (finite), the ZMP (2,) on the floor."""
        for key, p in (('com', com), ('zmp', None if zmp_xy is None else
                                      (zmp_xy[0], zmp_xy[1], 0.003))):
            if p is None:
                continue
            p = [float(v) for v in p]
            if not all(math.isfinite(v) for v in p):
                continue
            buf, n = self._points[key], self._n[key]
            buf[n] = p
            n += 1
            if n > self.max_points:      # keep every other point, the first one included
                kept = buf[0:n:2].copy()
                n = len(kept)
                buf[:n] = kept
            self._n[key] = n

    def items(self) -> list:
        """Return the two trails as line strips (empty trails are left out)."""
        out = []
        for ns, trail, rgba in (('com_trail', self.com, (0.85, 0.1, 0.85, 1.0)),
                                ('zmp_trail', self.zmp, (0.1, 0.4, 1.0, 1.0))):
            if len(trail) >= 2:
                out.append(SceneItem(ns, 0, 'line_strip', _EYE, (0.006, 0.0, 0.0), rgba,
                                     trail.copy()))
        return out


# --- what other nodes own -----------------------------------------------------------------

def footstep_items(steps, profile) -> list:
    """
    Return the planned footsteps as sole outlines: one line list (left blue, right green).

    ``steps``: objects with ``side`` ('left' / 'right'), ``x``, ``y`` (m), ``yaw`` (rad) in the
    world (:class:`~humanoid_vs_ros.robot.walking_types.Footstep`); ``profile``: the robot whose
    sole outlines are drawn (``RobotProfile.foot_outline``).
    """
    pts, cols = [], []
    for f in steps:
        x0, x1, y0, y1 = profile.foot_outline(f.side)
        c, s = math.cos(f.yaw), math.sin(f.yaw)
        corners = [(f.x + c * px - s * py, f.y + s * px + c * py, 0.004)
                   for px, py in ((x0, y0), (x1, y0), (x1, y1), (x0, y1))]
        rgba = (0.1, 0.3, 1.0, 1.0) if f.side == 'left' else (0.1, 0.75, 0.2, 1.0)
        for k in range(4):
            pts += [corners[k], corners[(k + 1) % 4]]
            cols += [rgba, rgba]
    if not pts:
        return [SceneItem('footsteps', 0, 'delete')]
    return [SceneItem('footsteps', 0, 'line_list', _EYE, (0.006, 0.0, 0.0), (1.0, 1.0, 1.0, 1.0),
                      np.array(pts), np.array(cols))]


def perceived_obstacle_items(position_world, radius: float, remembered: bool,
                             height: float = 0.5) -> list:
    """
    Return the perceived obstacle (x_o of eq. (33)) at ``position_world`` (2,), or deletions.

    ``position_world`` None: nothing known (both ids deleted). ``radius`` (m, NaN: unknown,
    drawn 0.05 m); ``remembered``: drawn grey and translucent, else orange.
    """
    if position_world is None:
        return [SceneItem('perceived_obstacle', i, 'delete') for i in (0, 1)]
    r = float(radius) if np.isfinite(radius) and radius > 0 else 0.05
    x, y = (float(v) for v in position_world[:2])
    rgba = (0.6, 0.6, 0.6, 0.45) if remembered else (1.0, 0.5, 0.0, 0.8)
    return [SceneItem('perceived_obstacle', 0, 'cylinder', pose(p=(x, y, height / 2)),
                      (2 * r, 2 * r, height), rgba),
            SceneItem('perceived_obstacle', 1, 'line_strip', pose(p=(x, y, 0.0)),
                      (0.01, 0.0, 0.0), rgba[:3] + (1.0,), circle_points(r + 0.02, z=0.008))]
