"""
The scene seen from above, drawn from the recorded ``/vs/scene`` markers (ROS-free), for hvs-video.

:class:`SceneState` replays the markers of a bag (add / replace / delete by namespace and id) as
:class:`~humanoid_vs_ros.sim.scene_markers.SceneItem`; :class:`TopView` draws a state as an
orthographic view of the ground plane, x to the right and y up, with a 0.5 m scale bar.

Decisions: a shape is drawn as the convex hull of its projected outline (boxes: 8 corners,
cylinders: two 16-point rims, spheres: a disc); triangles only when they face up or down (the
vertical poster is drawn by its box); the robot last, its parts in height order.
"""

import math

import cv2
from humanoid_vs_ros.sim.scene_markers import SceneItem
import numpy as np

#: visualization_msgs/Marker type -> SceneItem shape
SHAPE_OF_TYPE = {0: 'arrow', 1: 'box', 2: 'sphere', 3: 'cylinder', 4: 'line_strip',
                 5: 'line_list', 8: 'points', 9: 'text', 11: 'triangles'}
#: drawing order of the namespaces (unknown ones after 'world')
ORDER = ('world', 'security_circle', 'goal', 'footsteps', 'zmp_trail', 'com_trail',
         'perceived_obstacle', 'robot')
_BOX = np.array([[sx, sy, sz] for sx in (-0.5, 0.5) for sy in (-0.5, 0.5) for sz in (-0.5, 0.5)])
_RIM = np.array([[0.5 * math.cos(a), 0.5 * math.sin(a)]
                 for a in np.linspace(0, 2 * math.pi, 16, endpoint=False)])


def _pose(p, q) -> np.ndarray:
    x, y, z, w = q.x, q.y, q.z, q.w
    n = math.sqrt(x * x + y * y + z * z + w * w) or 1.0
    x, y, z, w = x / n, y / n, z / n, w / n
    T = np.eye(4)
    T[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                 [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                 [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    T[:3, 3] = (p.x, p.y, p.z)
    return T


def items_from_markers(markers) -> list:
    """
    Return SceneItems of decoded visualization_msgs/Marker objects (rosbags or rclpy).

    DELETE (2) gives a ``delete`` item; DELETEALL (3) a ``delete`` item with id -1 (the whole
    namespace); unknown types are skipped.
    """
    out = []
    for m in markers:
        action = int(m.action)
        if action in (2, 3):
            out.append(SceneItem(m.ns, -1 if action == 3 else int(m.id), 'delete'))
            continue
        shape = SHAPE_OF_TYPE.get(int(m.type))
        if shape is None:
            continue
        pts = np.array([[p.x, p.y, p.z] for p in m.points]).reshape(-1, 3)
        cols = np.array([[c.r, c.g, c.b, c.a] for c in m.colors]).reshape(-1, 4)
        out.append(SceneItem(m.ns, int(m.id), shape, _pose(m.pose.position, m.pose.orientation),
                             (m.scale.x, m.scale.y, m.scale.z),
                             (m.color.r, m.color.g, m.color.b, m.color.a),
                             pts if len(pts) else None,
                             cols if len(cols) == len(pts) and len(cols) else None, m.text))
    return out


class SceneState:
    """The markers shown at a time: the latest item of every (namespace, id)."""

    def __init__(self) -> None:
        """Start empty."""
        self.items: dict = {}

    def apply(self, items) -> None:
        """Add, replace or delete items (a ``delete`` with id -1 clears its namespace)."""
        for it in items:
            if it.shape != 'delete':
                self.items[(it.ns, it.marker_id)] = it
            elif it.marker_id == -1:
                self.items = {k: v for k, v in self.items.items() if k[0] != it.ns}
            else:
                self.items.pop((it.ns, it.marker_id), None)


def scene_bounds(points_xy: np.ndarray, margin: float = 0.4) -> tuple:
    """Return a square (x_min, x_max, y_min, y_max) around points (N, 2), m, with a margin."""
    p = np.asarray(points_xy, float).reshape(-1, 2)
    p = p[np.all(np.isfinite(p), axis=1)]
    if len(p) == 0:
        return (-1.0, 3.0, -2.0, 2.0)
    lo, hi = p.min(axis=0) - margin, p.max(axis=0) + margin
    c, half = (lo + hi) / 2, max(hi - lo) / 2
    return (c[0] - half, c[0] + half, c[1] - half, c[1] + half)


def _rgb(rgba) -> tuple:
    return tuple(int(round(255 * min(1.0, max(0.0, float(v))))) for v in rgba[:3])


class TopView:
    """An orthographic top view of ``bounds`` (x_min, x_max, y_min, y_max) in m, ``size`` px."""

    def __init__(self, bounds: tuple, size: int = 480) -> None:
        """Set the world-to-pixel map (square pixels, x right, y up)."""
        self.bounds = bounds
        self.size = int(size)
        self.scale = self.size / (bounds[1] - bounds[0])

    def px(self, xy: np.ndarray) -> np.ndarray:
        """Return pixel coordinates (N, 2) of world points (N, >= 2), as float."""
        xy = np.asarray(xy, float).reshape(-1, np.shape(xy)[-1])
        return np.stack([(xy[:, 0] - self.bounds[0]) * self.scale,
                         (self.bounds[3] - xy[:, 1]) * self.scale], axis=1)

    def _poly(self, img, xy, rgb, alpha: float) -> None:
        hull = cv2.convexHull(np.round(self.px(xy) * 16).astype(np.int32))
        if alpha >= 0.99:
            cv2.fillConvexPoly(img, hull, rgb, cv2.LINE_AA, 4)
            return
        layer = img.copy()
        cv2.fillConvexPoly(layer, hull, rgb, cv2.LINE_AA, 4)
        cv2.addWeighted(layer, alpha, img, 1 - alpha, 0, img)

    def _item(self, img, it: SceneItem) -> None:
        T, s, rgb, a = np.asarray(it.pose, float), np.asarray(it.scale, float), _rgb(it.rgba), \
            float(it.rgba[3])
        if it.shape == 'box':
            self._poly(img, (_BOX * s) @ T[:3, :3].T + T[:3, 3], rgb, a)
        elif it.shape == 'cylinder':
            rim = np.vstack([np.c_[_RIM * s[:2], np.full(16, z * s[2])] for z in (-0.5, 0.5)])
            self._poly(img, rim @ T[:3, :3].T + T[:3, 3], rgb, a)
        elif it.shape == 'sphere':
            c = self.px(T[:3, 3])[0]
            cv2.circle(img, tuple(np.round(c * 16).astype(int)),
                       max(1, int(round(max(s) / 2 * self.scale * 16))), rgb, -1, cv2.LINE_AA, 4)
        elif it.shape in ('line_strip', 'line_list', 'points'):
            p = np.round(self.px(it.world_points()) * 16).astype(np.int32)
            width = max(1, int(round(s[0] * self.scale)))
            if it.shape == 'line_strip' and len(p) >= 2:
                cv2.polylines(img, [p], False, rgb, width, cv2.LINE_AA, 4)
            elif it.shape == 'line_list':
                cols = it.colors
                for k in range(0, len(p) - 1, 2):
                    c = _rgb(cols[k]) if cols is not None else rgb
                    cv2.line(img, tuple(p[k]), tuple(p[k + 1]), c, width, cv2.LINE_AA, 4)
            else:
                for q in p:
                    cv2.circle(img, tuple(q), 16 * width, rgb, -1, cv2.LINE_AA, 4)
        elif it.shape == 'triangles':
            w = it.world_points().reshape(-1, 3, 3)
            n = np.cross(w[:, 1] - w[:, 0], w[:, 2] - w[:, 0])
            up = np.abs(n[:, 2]) > 0.5 * np.linalg.norm(n, axis=1)
            for k in np.flatnonzero(up):
                c = _rgb(it.colors[3 * k]) if it.colors is not None else rgb
                cv2.fillConvexPoly(img, np.round(self.px(w[k]) * 16).astype(np.int32), c,
                                   cv2.LINE_AA, 4)
        elif it.shape == 'arrow':
            a0 = self.px(T[:3, 3])[0]
            a1 = self.px(T[:3, 3] + s[0] * T[:3, 0])[0]
            cv2.arrowedLine(img, tuple(np.round(a0).astype(int)), tuple(np.round(a1).astype(int)),
                            rgb, 2, cv2.LINE_AA, 0, 0.3)
        elif it.shape == 'text':
            c = self.px(T[:3, 3])[0]
            cv2.putText(img, it.text, (int(c[0]) + 6, int(c[1]) - 6), cv2.FONT_HERSHEY_SIMPLEX,
                        0.45, rgb, 1, cv2.LINE_AA)

    def draw(self, state: SceneState, t: float | None = None) -> np.ndarray:
        """Return the top view (size, size, 3) RGB uint8 of ``state`` at time ``t`` (s)."""
        img = np.full((self.size, self.size, 3), 232, np.uint8)
        x0, x1, y0, y1 = self.bounds
        for gx in np.arange(math.ceil(x0 / 0.5) * 0.5, x1, 0.5):      # 0.5 m grid
            u = int(round((gx - x0) * self.scale))
            cv2.line(img, (u, 0), (u, self.size - 1), (215, 215, 215), 1)
        for gy in np.arange(math.ceil(y0 / 0.5) * 0.5, y1, 0.5):
            v = int(round((y1 - gy) * self.scale))
            cv2.line(img, (0, v), (self.size - 1, v), (215, 215, 215), 1)
        rank = {ns: i for i, ns in enumerate(ORDER)}
        items = sorted(state.items.values(),
                       key=lambda it: (rank.get(it.ns, 0.5), float(np.asarray(it.pose)[2, 3])))
        for it in items:
            self._item(img, it)
        bar = int(round(0.5 * self.scale))
        cv2.line(img, (10, self.size - 12), (10 + bar, self.size - 12), (30, 30, 30), 2)
        cv2.putText(img, '0.5 m', (14 + bar, self.size - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.4,
                    (30, 30, 30), 1, cv2.LINE_AA)
        if t is not None:
            cv2.putText(img, f't = {t:6.2f} s', (8, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
                        (30, 30, 30), 1, cv2.LINE_AA)
        return img
