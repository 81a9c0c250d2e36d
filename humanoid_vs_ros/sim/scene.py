"""
Configurable scenes (``config/scenes/<name>.yaml``) and the full MJCF they build.

A scene file uses the ROS 2 parameter layout (``mujoco_sim: ros__parameters: {...}``) with nested
dictionaries only, so that the same file can be handed to the bridge node. It describes the robot's
initial pose, a textured poster on a wall (texture from :func:`humanoid_vs_ros.sim.texture.poster`,
generated at build time and passed to MuJoCo as an in-memory asset; nothing is downloaded; or the
user's own PNG/JPEG ``poster.image``), the eye-to-hand dot pattern mounted on the robot
(:func:`humanoid_vs_ros.sim.texture.dot_pattern`), named obstacles (cylinders such as the paper's
0.44 m tube, boxes) and a fixed camera looking down at the walking area.

Poster image decisions: ``poster.width`` is the physical width and the height follows from the
image's aspect (a stated ``height`` is replaced); a relative path is relative to the scene file's
directory; the texture is the image resampled (area) to at most :data:`POSTER_MAX_TEXTURE_PX` on
its long side; a derived height that puts the lower edge below the floor is an error.

Texture mapping (verified by rendering, see ``test/test_sim_sensors.py``): a textured box shows the
image on its local +z face with pixel column u along local +x and row v along local -y, the image
filling the face edge to edge. Posters and the pattern are therefore boxes whose local +z is the
face normal.
"""

from dataclasses import dataclass, field
import glob
import math
import os

import cv2
from humanoid_vs_ros.config import config_dirs
from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.robot import model as robot_model
from humanoid_vs_ros.robot import model_file
from humanoid_vs_ros.robot.profiles import load_profile, RobotProfile
from humanoid_vs_ros.sim import texture
import mujoco
import numpy as np
import yaml

FIXED_CAMERA = 'FixedTop'
NODE_NAME = 'mujoco_sim'
#: Longest side of a poster image texture (px); larger images are resampled down to it.
POSTER_MAX_TEXTURE_PX = 2048
#: Smallest poster image side accepted (px).
POSTER_MIN_IMAGE_PX = 16
POSTER_IMAGE_SUFFIXES = ('.png', '.jpg', '.jpeg')
#: Keys of one obstacle entry of a scene file.
OBSTACLE_KEYS = ('shape', 'x', 'y', 'yaw', 'size')


def scene_dirs() -> list:
    """Return the directories searched for ``<name>.yaml`` scene files (source tree, install)."""
    dirs = [str(d / 'scenes') for d in config_dirs()]
    return [d for d in dirs if os.path.isdir(d)]


def list_scenes() -> list:
    """Return the sorted names of the available scene files."""
    names = set()
    for d in scene_dirs():
        names.update(os.path.splitext(os.path.basename(p))[0]
                     for p in glob.glob(os.path.join(d, '*.yaml')))
    return sorted(names)


def _finite(name: str, value, lo=-1e3, hi=1e3) -> float:
    """Return ``value`` as float or raise naming the parameter."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InvalidParameterError(f'{name}={value!r} is not a number') from None
    if not (math.isfinite(v) and lo <= v <= hi):
        raise InvalidParameterError(f'{name}={v} outside [{lo}, {hi}]')
    return v


def read_poster_image(path: str) -> np.ndarray:
    """
    Return the RGB pixels (h, w, 3) uint8 of a PNG or JPEG poster image.

    Raises InvalidParameterError naming ``poster.image`` when the file is missing, not PNG/JPEG,
    unreadable or smaller than :data:`POSTER_MIN_IMAGE_PX` on a side.
    """
    if not isinstance(path, str) or not path:
        raise InvalidParameterError(f'poster.image={path!r}: expected a PNG or JPEG file path')
    if not path.lower().endswith(POSTER_IMAGE_SUFFIXES):
        raise InvalidParameterError(f'poster.image={path!r}: expected a PNG or JPEG file '
                                    f'({", ".join(POSTER_IMAGE_SUFFIXES)})')
    if not os.path.isfile(path):
        raise InvalidParameterError(f'poster.image={path!r}: no such file')
    bgr = cv2.imread(path, cv2.IMREAD_COLOR)
    if bgr is None:
        raise InvalidParameterError(f'poster.image={path!r}: not a readable PNG or JPEG image')
    h, w = bgr.shape[:2]
    if min(h, w) < POSTER_MIN_IMAGE_PX:
        raise InvalidParameterError(f'poster.image={path!r}: {w} x {h} px, each side must be '
                                    f'at least {POSTER_MIN_IMAGE_PX} px')
    return np.ascontiguousarray(bgr[..., ::-1])


@dataclass(frozen=True)
class PosterConfig:
    """
    Textured poster: face centre (m), face normal yaw (rad), size (m), texture seed or image.

    With ``image`` (a PNG/JPEG path) the texture is that image and ``height`` is
    ``width * rows / cols`` (aspect kept); else the texture is ``texture.poster(seed=seed)``.
    """

    x: float = 2.6
    y: float = 0.0
    z: float = 0.5
    yaw: float = math.pi
    width: float = 1.0
    height: float = 0.75
    seed: int = 7
    wall: bool = True
    image: str = ''

    def __post_init__(self):
        """Validate sizes, the seed and the image; derive the height of an image poster."""
        _finite('poster.width', self.width, 0.05, 20.0)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or not (
                0 <= self.seed < 2 ** 32):
            raise InvalidParameterError(f'poster.seed={self.seed!r}: expected an integer in '
                                        f'[0, 2^32)')
        if self.image:
            h, w = read_poster_image(self.image).shape[:2]
            object.__setattr__(self, 'height', float(self.width) * h / w)
            if self.z - self.height / 2 < 0.0:
                raise InvalidParameterError(
                    f'poster.image={self.image!r}: its aspect ({w} x {h} px) makes the '
                    f'{self.width:g} m wide poster {self.height:.3f} m tall, so its lower edge '
                    f'is {self.height / 2 - self.z:.3f} m below the floor at poster.z = '
                    f'{self.z:g} m; give a smaller poster.width or a larger poster.z')
        _finite('poster.height', self.height, 0.05, 20.0)
        for k in ('x', 'y', 'z', 'yaw'):
            _finite(f'poster.{k}', getattr(self, k))

    def texture(self) -> np.ndarray:
        """Return the RGB pixels (h, w, 3) uint8: the image (long side <= 2048 px) or seed's."""
        if not self.image:
            return texture.poster(seed=self.seed)
        img = read_poster_image(self.image)
        scale = POSTER_MAX_TEXTURE_PX / max(img.shape[:2])
        if scale < 1.0:
            size = (max(1, round(img.shape[1] * scale)), max(1, round(img.shape[0] * scale)))
            img = cv2.resize(img, size, interpolation=cv2.INTER_AREA)
        return img

    def frame(self) -> tuple:
        """Return (centre (3,), R_world_poster (3,3)); columns: image right, image up, normal."""
        n = np.array([math.cos(self.yaw), math.sin(self.yaw), 0.0])
        right = np.cross(-n, [0.0, 0.0, 1.0])
        up = np.cross(n, right)
        return np.array([self.x, self.y, self.z]), np.stack([right, up, n], axis=1)


@dataclass(frozen=True)
class PatternConfig:
    """Eye-to-hand dot pattern on the robot: grid and physical pixel size (m per pixel)."""

    rows: int = 3
    cols: int = 4
    pitch_px: int = 60
    radius_px: int = 14
    margin_px: int = 40
    metres_per_px: float = 0.0006

    def __post_init__(self):
        """Validate the scale (the grid itself is validated by texture.dot_pattern)."""
        _finite('pattern.metres_per_px', self.metres_per_px, 1e-5, 0.01)

    def image(self) -> np.ndarray:
        """Return the RGB pattern image."""
        return texture.dot_pattern(self.rows, self.cols, self.pitch_px, self.radius_px,
                                   self.margin_px)

    def half_size(self) -> tuple:
        """Return the plate half size (x, y) in m."""
        h, w = self.image().shape[:2]
        return (w * self.metres_per_px / 2, h * self.metres_per_px / 2)

    def dots_in_plate(self) -> np.ndarray:
        """
        Return dot centres in the plate frame (top face centre), shape (rows*cols, 3).

        Row-major order.

        Pixel index c maps to x = -hx + (c + 0.5) s (the texture spans the face edge to edge).
        """
        hx, hy = self.half_size()
        s = self.metres_per_px
        pts = []
        for i in range(self.rows):
            for j in range(self.cols):
                u, v = self.margin_px + j * self.pitch_px, self.margin_px + i * self.pitch_px
                pts.append((-hx + (u + 0.5) * s, hy - (v + 0.5) * s, 0.002))
        return np.array(pts)


@dataclass(frozen=True)
class ObstacleConfig:
    """A static obstacle on the floor: 'cylinder' size (radius, height), 'box' (lx, ly, lz)."""

    name: str
    shape: str
    x: float
    y: float
    size: tuple
    yaw: float = 0.0

    def __post_init__(self):
        """Validate shape and size."""
        if self.shape not in ('cylinder', 'box'):
            raise InvalidParameterError(
                f"obstacle {self.name!r}: shape={self.shape!r}, valid: 'cylinder', 'box'")
        n = 2 if self.shape == 'cylinder' else 3
        if len(self.size) != n:
            raise InvalidParameterError(f'obstacle {self.name!r}: size needs {n} values')
        for v in self.size:
            _finite(f'obstacles.{self.name}.size', v, 0.005, 10.0)
        for k in ('x', 'y', 'yaw'):
            _finite(f'obstacles.{self.name}.{k}', getattr(self, k))

    def height(self) -> float:
        """Return how tall the obstacle is, in m."""
        return float(self.size[-1])


@dataclass(frozen=True)
class FixedCameraConfig:
    """Fixed camera looking straight down; image top points along world yaw ``yaw``."""

    x: float = 1.0
    y: float = 0.0
    z: float = 3.0
    yaw: float = 0.0
    fovy: float = 60.0
    width: int = 640
    height: int = 480

    def __post_init__(self):
        """Validate."""
        _finite('fixed_camera.fovy', self.fovy, 5.0, 150.0)
        _finite('fixed_camera.z', self.z, 0.3, 50.0)
        _finite('fixed_camera.width', self.width, 16, 4096)
        _finite('fixed_camera.height', self.height, 16, 4096)


@dataclass(frozen=True)
class SceneConfig:
    """
    A full scene; ``poster``/``pattern`` None when absent.

    ``floor_texture``: checkered floor (costs about 3 ms per 640 x 480 frame on a CPU renderer;
    plain grey by default). ``markers``: red emissive spheres (x, y, z, radius) for camera tests.
    """

    name: str = 'custom'
    robot_x: float = 0.0
    robot_y: float = 0.0
    robot_yaw: float = 0.0
    poster: PosterConfig = None
    pattern: PatternConfig = None
    fixed_camera: FixedCameraConfig = field(default_factory=FixedCameraConfig)
    obstacles: tuple = ()
    markers: tuple = ()
    floor_texture: bool = False

    def __post_init__(self):
        """Validate the initial pose, obstacle names and markers ((x, y, z, radius) spheres)."""
        for i, mk in enumerate(self.markers):
            if len(mk) != 4:
                raise InvalidParameterError(f'markers[{i}] must be (x, y, z, radius), got {mk}')
            for v in mk:
                _finite(f'markers[{i}]', v)
        for k in ('robot_x', 'robot_y', 'robot_yaw'):
            _finite(k, getattr(self, k))
        names = [o.name for o in self.obstacles]
        if len(set(names)) != len(names):
            raise InvalidParameterError(f'obstacle names must be unique, got {names}')


def _section(params: dict, key: str, cls, **fixed):
    """Build dataclass ``cls`` from ``params[key]`` (None when absent or enabled: false)."""
    sub = params.get(key)
    if sub is None:
        return None
    sub = dict(sub)
    if not sub.pop('enabled', True):
        return None
    valid = set(cls.__dataclass_fields__)
    unknown = set(sub) - valid
    if unknown:
        raise InvalidParameterError(
            f'{key}: unknown keys {sorted(unknown)}; valid: {sorted(valid)}')
    return cls(**sub, **fixed)


def scene_from_dict(params: dict, name: str = 'custom', base_dir: str | None = None
                    ) -> SceneConfig:
    """
    Build a :class:`SceneConfig` from a ``ros__parameters`` dictionary.

    ``base_dir``: the directory a relative ``poster.image`` path is relative to (the scene
    file's; None: the working directory).
    """
    robot = params.get('robot', {}) or {}
    poster = params.get('poster')
    if isinstance(poster, dict) and poster.get('image') and base_dir is not None \
            and isinstance(poster['image'], str) and not os.path.isabs(poster['image']):
        params = dict(params, poster=dict(poster, image=os.path.join(base_dir,
                                                                     poster['image'])))
    obstacles = []
    for oname in params.get('obstacle_names', []) or []:
        spec = dict((params.get('obstacles') or {}).get(oname) or {})
        if not spec:
            raise InvalidParameterError(f'obstacle {oname!r} listed but not described')
        unknown = sorted(set(spec) - set(OBSTACLE_KEYS))
        if unknown:
            raise InvalidParameterError(f'obstacles.{oname}: unknown keys {unknown}; valid: '
                                        f'{sorted(OBSTACLE_KEYS)}')
        obstacles.append(ObstacleConfig(name=oname, shape=spec.get('shape', 'box'),
                                        x=spec.get('x', 0.0), y=spec.get('y', 0.0),
                                        size=tuple(spec.get('size', ())),
                                        yaw=spec.get('yaw', 0.0)))
    cam = _section(params, 'fixed_camera', FixedCameraConfig)
    return SceneConfig(name=params.get('scene_name', name), robot_x=robot.get('x', 0.0),
                       robot_y=robot.get('y', 0.0), robot_yaw=robot.get('yaw', 0.0),
                       poster=_section(params, 'poster', PosterConfig),
                       pattern=_section(params, 'pattern', PatternConfig),
                       fixed_camera=cam if cam is not None else FixedCameraConfig(),
                       obstacles=tuple(obstacles),
                       floor_texture=bool(params.get('floor_texture', False)))


def scene_from_flat(params: dict, name: str = 'custom') -> SceneConfig:
    """
    Build a scene from flat ROS 2 parameter names (``'poster.x': 2.6``, ``'obstacles.tube.x'``).

    This is what a node gets from ``get_parameters_by_prefix('')`` after loading a scene file.
    """
    nested = {}
    for key, value in params.items():
        parts = key.split('.')
        d = nested
        for p in parts[:-1]:
            d = d.setdefault(p, {})
        d[parts[-1]] = value
    return scene_from_dict(nested, name)


def scene_path(name_or_path: str) -> str:
    """
    Return the file of a scene given by name (``config/scenes/<name>.yaml``) or by path.

    Raises InvalidParameterError listing the valid names when the scene does not exist.
    """
    path = name_or_path
    if not (os.path.isfile(path) and path.endswith('.yaml')):
        path = None
        for d in scene_dirs():
            cand = os.path.join(d, f'{name_or_path}.yaml')
            if os.path.isfile(cand):
                path = cand
                break
    if path is None:
        raise InvalidParameterError(
            f'unknown scene {name_or_path!r}; valid scenes: {", ".join(list_scenes())}')
    return path


def load_scene_params(name_or_path: str) -> tuple:
    """Return (``ros__parameters`` dict, file path) of a scene given by name or path."""
    path = scene_path(name_or_path)
    with open(path, encoding='utf-8') as f:
        try:
            doc = yaml.safe_load(f) or {}
        except yaml.YAMLError as exc:
            raise InvalidParameterError(f'{path}: not valid YAML: {exc}') from None
    try:
        params = doc[NODE_NAME]['ros__parameters']
    except (KeyError, TypeError):
        raise InvalidParameterError(
            f'{path}: expected "{NODE_NAME}: ros__parameters:" layout') from None
    if not isinstance(params, dict):
        raise InvalidParameterError(f'{path}: ros__parameters must be a mapping')
    return params, path


def write_scene(params: dict, path: str, header: str = '') -> None:
    """Write a scene file (``mujoco_sim: ros__parameters: params``) with a comment header."""
    text = yaml.safe_dump({NODE_NAME: {'ros__parameters': params}}, sort_keys=False)
    lines = [f'# {line}' for line in header.splitlines()]
    with open(path, 'w', encoding='utf-8') as f:
        f.write('\n'.join(lines + [text]))


def load_scene(name_or_path: str) -> SceneConfig:
    """
    Load a scene by name (``config/scenes/<name>.yaml``) or by file path.

    Raises InvalidParameterError listing the valid names when the scene does not exist.
    """
    params, path = load_scene_params(name_or_path)
    return scene_from_dict(params, os.path.splitext(os.path.basename(path))[0],
                           base_dir=os.path.dirname(os.path.abspath(path)))


def _png(img_rgb: np.ndarray) -> bytes:
    """Encode an RGB image as PNG bytes."""
    ok, buf = cv2.imencode('.png', np.ascontiguousarray(img_rgb[..., ::-1]))
    assert ok
    return buf.tobytes()


def _quat_from_matrix(R: np.ndarray) -> np.ndarray:
    """Return the MuJoCo quaternion (w, x, y, z) of a rotation matrix."""
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).ravel())
    return q


def build_mjcf(scene: SceneConfig, robot: robot_model.RobotParams | None,
               model_name: str = 'nao') -> tuple:
    """
    Return (MJCF string, assets dict name -> bytes) of the scene with the generated robot.

    ``robot`` None: the scene without a robot (a robot from a file is attached to it by
    :func:`build_model`).
    """
    v = robot_model._v
    assets = {}
    asset_xml = ['<texture name="grid" type="2d" builtin="checker" rgb1="0.55 0.55 0.5" '
                 'rgb2="0.45 0.45 0.42" width="512" height="512"/>',
                 '<material name="floor" texture="grid" texrepeat="8 8" texuniform="true"/>',
                 '<material name="marker" rgba="1 0 0 1" emission="1" specular="0"/>']
    world = []
    if scene.poster is not None:
        p = scene.poster
        assets['poster.png'] = _png(p.texture())
        asset_xml.append('<texture name="poster" type="2d" file="poster.png"/>')
        asset_xml.append('<material name="poster" texture="poster" emission="0.6" '
                         'specular="0" shininess="0"/>')
        c, R = p.frame()
        t = 0.005
        q = _quat_from_matrix(R)
        world.append(f'<geom name="poster" type="box" size="{v((p.width / 2, p.height / 2, t))}" '
                     f'pos="{v(c - R[:, 2] * t)}" quat="{v(q)}" material="poster" '
                     f'contype="0" conaffinity="1"/>')
        if p.wall:
            wt, hh = 0.05, max(1.0, p.z + p.height)
            wc = c - R[:, 2] * (2 * t + wt)
            wc[2] = hh / 2
            world.append(f'<geom name="wall" type="box" '
                         f'size="{v((max(3.0, p.width), hh / 2, wt))}" '
                         f'pos="{v(wc)}" quat="{v(q)}" '
                         f'rgba="0.8 0.8 0.78 1" contype="0" conaffinity="1"/>')
    pattern_mat = ''
    pattern_half = (0.08, 0.06)
    if scene.pattern is not None:
        assets['pattern.png'] = _png(scene.pattern.image())
        asset_xml.append('<texture name="pattern" type="2d" file="pattern.png"/>')
        asset_xml.append('<material name="pattern" texture="pattern" emission="0.6" '
                         'specular="0"/>')
        pattern_mat = 'pattern'
        pattern_half = scene.pattern.half_size()
    for o in scene.obstacles:
        pos = (o.x, o.y, o.height() / 2)
        if o.shape == 'cylinder':
            size = (o.size[0], o.size[1] / 2)
        else:
            size = (o.size[0] / 2, o.size[1] / 2, o.size[2] / 2)
        # Red: the eye-to-hand detector finds obstacles by colour (config/vision.yaml, red HSV).
        world.append(f'<body name="obstacle_{o.name}" pos="{v(pos)}" euler="0 0 {o.yaw}">'
                     f'<geom name="obstacle_{o.name}" type="{o.shape}" size="{v(size)}" '
                     f'rgba="0.85 0.1 0.1 1" contype="0" conaffinity="1"/></body>')
    for i, (mx, my, mz, mr) in enumerate(scene.markers):
        world.append(f'<geom name="marker{i}" type="sphere" size="{mr}" pos="{v((mx, my, mz))}" '
                     f'material="marker" contype="0" conaffinity="0"/>')
    fc = scene.fixed_camera
    cy, sy = math.cos(fc.yaw), math.sin(fc.yaw)
    # Looking down: camera -z = world -z; image up (camera y) = (cos yaw, sin yaw, 0).
    world.append(f'<camera name="{FIXED_CAMERA}" pos="{v((fc.x, fc.y, fc.z))}" '
                 f'xyaxes="{v((sy, -cy, 0, cy, sy, 0))}" fovy="{fc.fovy}" '
                 f'resolution="{int(fc.width)} {int(fc.height)}"/>')
    if robot is None:
        body = defaults = actuators = ''
    else:
        body = robot_model.robot_body(robot, pattern_mat, pattern_half)
        defaults = robot_model.robot_defaults()
        actuators = robot_model.robot_actuators(robot)
    floor_mat = 'material="floor"' if scene.floor_texture else 'rgba="0.5 0.5 0.48 1"'
    xml = f"""<mujoco model="{model_name}_{scene.name}">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" integrator="implicitfast" cone="pyramidal"/>
  <statistic extent="2" center="1 0 0.3"/>
  <visual>
    <quality shadowsize="0" offsamples="0"/>
    <map znear="0.005" zfar="25"/>
    <headlight ambient="0.5 0.5 0.5" diffuse="0.4 0.4 0.4" specular="0 0 0"/>
  </visual>
  {defaults}
  <asset>
    {chr(10).join(asset_xml)}
  </asset>
  <worldbody>
    <light name="sun" directional="true" castshadow="false" pos="0 0 5" dir="0.3 0.2 -1"
           diffuse="0.5 0.5 0.5"/>
    <geom name="floor" type="plane" size="0 0 0.05" {floor_mat} contype="0"
          conaffinity="1" condim="3" friction="1 0.005 0.0001"/>
    {chr(10).join(world)}
    {body}
  </worldbody>
  {actuators}
</mujoco>"""
    return xml, assets


def build_model(scene: SceneConfig, robot: robot_model.RobotParams = None,
                profile: RobotProfile | None = None) -> mujoco.MjModel:
    """
    Compile the scene with the robot of ``profile`` (None: the default) into an MjModel.

    ``mjcf: generated``: the robot's MJCF is generated with the scene (``robot`` its actuation).
    ``mjcf: file``: the scene is compiled without a robot and the file's robot attached
    (:mod:`humanoid_vs_ros.robot.model_file`); ``robot`` must then be None (the file's gains
    are kept); the eye-to-hand dot plate of a scene with a pattern is added to the attached
    robot's root body (:func:`humanoid_vs_ros.robot.model_file.mount_pattern`), as the generated
    robot carries it.

    Decision: the offscreen framebuffer (``vis.global_.offwidth/offheight``) is the size of the
    model's largest camera image: every camera fits, and a larger buffer costs render time on
    every frame, whatever the viewport (a 640 x 480 frame in a 1280 x 960 buffer: about 1 ms
    more on Mesa's CPU renderer, docs/decisions.md).
    """
    profile = profile or load_profile()
    if profile.mjcf == 'generated':
        robot = robot or robot_model.RobotParams()
        xml, assets = build_mjcf(scene, robot, model_name=profile.name)
        model = mujoco.MjModel.from_xml_string(xml, assets)
    else:
        if robot is not None:
            raise InvalidParameterError(f'robot {profile.name!r} (mjcf: file) keeps its '
                                        'own actuators: RobotParams do not apply')
        xml, assets = build_mjcf(scene, None, model_name=profile.name)
        spec = mujoco.MjSpec.from_string(xml)
        spec.assets = assets
        model_file.attach(spec, profile)
        if scene.pattern is not None:
            model_file.mount_pattern(spec, profile, 'pattern', scene.pattern.half_size())
        model = model_file.compile_spec(spec)
    if model.ncam:
        model.vis.global_.offwidth = int(model.cam_resolution[:, 0].max())
        model.vis.global_.offheight = int(model.cam_resolution[:, 1].max())
    return model
