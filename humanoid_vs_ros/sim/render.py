"""
Offscreen rendering of all cameras of a model through ONE OpenGL context.

Why not one ``mujoco.Renderer`` per camera resolution: each owns a GL context, and alternating
between two EGL contexts on Mesa's CPU renderer (llvmpipe) costs a synchronisation per switch
(docs/decisions.md). Here one context and one offscreen framebuffer (sized
by ``<visual><global offwidth/offheight>``) serve every camera: each frame renders into the
lower-left ``W x H`` viewport of the camera's resolution and reads it back.

Decisions: the GL back-end is ``MUJOCO_GL`` when the user set it, else EGL (headless, Mesa's CPU
renderer here), chosen when the first renderer is made, never at import; Mesa rasterizes on the
calling thread (``LP_NUM_THREADS=0``) unless the user set ``LP_NUM_THREADS``: a frame waits for
its pixels either way, and a rasterizer thread of its own costs CPU and contends on a loaded
machine (the image is the same bytes; docs/decisions.md).

Depth: MuJoCo renders with a reversed-Z float depth buffer; the readings are converted to metres
along the optical axis with the same float64 formula as ``mujoco.Renderer`` (exact to about a
micrometre at 3.5 m, see ``test/test_sim_sensors.py``). Depth frames use the segmentation flags
(no lighting or texturing), which gives the same z-buffer for less work.
"""

import os

from humanoid_vs_ros.errors import InvalidInputError
import mujoco
import numpy as np


def gl_context(width: int, height: int):
    """Return an offscreen GL context: ``MUJOCO_GL``'s back-end if set, else EGL (module doc)."""
    os.environ.setdefault('LP_NUM_THREADS', '0')
    if os.environ.get('MUJOCO_GL'):
        return mujoco.GLContext(width, height)
    try:
        from mujoco.egl import GLContext
    except (ImportError, OSError):
        return mujoco.GLContext(width, height)
    return GLContext(width, height)


class CameraRenderer:
    """RGB and depth images of the model's fixed cameras, in a single GL context."""

    def __init__(self, model: mujoco.MjModel, max_geom: int = 2000):
        """Create the GL context, MuJoCo render context and scene for ``model``."""
        self.model = model
        w, h = int(model.vis.global_.offwidth), int(model.vis.global_.offheight)
        self._size = (w, h)
        try:
            self._gl = gl_context(w, h)
            self._gl.make_current()
            self._ctx = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100.value)
        except Exception as exc:  # noqa: B902 - GL back-ends raise assorted types
            raise RuntimeError(
                'no offscreen OpenGL context: install EGL (Mesa) or set MUJOCO_GL to a working '
                'back-end before mujoco is first imported') from exc
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._ctx)
        self._ctx.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        self._scene = mujoco.MjvScene(model, maxgeom=max_geom)
        self._opt = mujoco.MjvOption()
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._buffers = {}
        extent = float(model.stat.extent)
        near = np.float32(model.vis.map.znear * extent)
        far = np.float32(model.vis.map.zfar * extent)
        c = -(far + near) / (far - near)
        d = -(np.float32(2) * far * near) / (far - near)
        self._c = float(np.float32(-0.5) * c - np.float32(0.5))
        self._d = float(np.float32(-0.5) * d)

    def _prepare(self, data: mujoco.MjData, cam_id: int, depth: bool,
                 hidden_groups: tuple = ()) -> mujoco.MjrRect:
        """Update the scene for camera ``cam_id`` (``hidden_groups``: geom groups left out)."""
        w, h = (int(v) for v in self.model.cam_resolution[cam_id])
        if w > self._size[0] or h > self._size[1]:
            raise InvalidInputError(f'camera resolution {w}x{h} exceeds the offscreen buffer '
                                    f'{self._size[0]}x{self._size[1]}')
        self._gl.make_current()
        self._cam.fixedcamid = cam_id
        shown = [int(self._opt.geomgroup[g]) for g in hidden_groups]
        for g in hidden_groups:
            self._opt.geomgroup[g] = 0
        mujoco.mjv_updateScene(self.model, data, self._opt, None, self._cam,
                               mujoco.mjtCatBit.mjCAT_ALL.value, self._scene)
        for g, v in zip(hidden_groups, shown):
            self._opt.geomgroup[g] = v
        self._scene.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = depth
        self._scene.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = depth
        rect = mujoco.MjrRect(0, 0, w, h)
        mujoco.mjr_render(rect, self._scene, self._ctx)
        return rect

    def _buffer(self, key: tuple, shape: tuple, dtype) -> np.ndarray:
        """Return a cached read-back buffer."""
        buf = self._buffers.get(key)
        if buf is None:
            buf = self._buffers[key] = np.empty(shape, dtype)
        return buf

    def rgb(self, data: mujoco.MjData, cam_id: int, hidden_groups: tuple = ()) -> np.ndarray:
        """Return the RGB image (H, W, 3) uint8 of camera ``cam_id``, row 0 at the top."""
        rect = self._prepare(data, cam_id, False, hidden_groups)
        buf = self._buffer(('rgb', rect.width, rect.height), (rect.height, rect.width, 3),
                           np.uint8)
        mujoco.mjr_readPixels(buf, None, rect, self._ctx)
        return buf[::-1].copy()

    def depth(self, data: mujoco.MjData, cam_id: int, hidden_groups: tuple = ()) -> np.ndarray:
        """Return the depth image (H, W) float32 in metres along the optical axis."""
        rect = self._prepare(data, cam_id, True, hidden_groups)
        buf = self._buffer(('depth', rect.width, rect.height), (rect.height, rect.width),
                           np.float32)
        mujoco.mjr_readPixels(None, buf, rect, self._ctx)
        z = self._d / (buf[::-1].astype(np.float64) + self._c)
        return z.astype(np.float32)

    def close(self) -> None:
        """Release the GL resources."""
        if self._gl is not None:
            self._gl.make_current()
            self._ctx.free()
            self._gl.free()
            self._gl = None
