"""Headless OpenGL for MuJoCo: choose a backend (EGL, then OSMesa) and render offscreen.

MuJoCo's Python renderer picks its OpenGL context from ``MUJOCO_GL`` when ``mujoco`` is first imported; the
project imports it early (the simulator), so :class:`OffscreenRenderer` makes its own context from the chosen
backend's module (``mujoco.egl`` or ``mujoco.osmesa``) instead. :func:`select_backend` keeps a ``MUJOCO_GL``
the user set; otherwise it tries ``egl``, then ``osmesa``, each in a short child process (a failed backend can
leave PyOpenGL unusable for another one in the same process), and says what to install when neither works.
"""

import os
import subprocess
import sys
from typing import Any, Callable, Dict, Iterable, Optional, Tuple

import numpy as np
from numpy.typing import ArrayLike

BACKENDS = ('egl', 'osmesa')
INSTALL_HINT = ('no headless OpenGL backend works here: MuJoCo needs EGL (Mesa: `apt-get install libegl1 '
                'libgl1-mesa-dri`, or a GPU driver) or OSMesa (`apt-get install libosmesa6`); '
                'then run again, or choose one with MUJOCO_GL=egl|osmesa')
_PROBE = ('import sys; from mujoco.{0} import GLContext; c = GLContext(16, 16); c.make_current(); '
          'import mujoco; m = mujoco.MjModel.from_xml_string("<mujoco/>"); '
          'x = mujoco.MjrContext(m, mujoco.mjtFontScale.mjFONTSCALE_100); x.free(); c.free()')
_CHOSEN: Dict[str, str] = {}
#: An overlay: (``mjtGridPos`` grid position, left text, right text).
Overlay = Tuple[Any, str, str]


class RenderUnavailable(RuntimeError):
    """No OpenGL backend can render here (the message says what to install)."""


def probe(backend: str, timeout: float = 60.0) -> Optional[str]:
    """Return None if ``backend`` renders in a child process, else the reason it does not."""
    env = dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend)
    try:
        done = subprocess.run([sys.executable, '-c', _PROBE.format(backend)], env=env, capture_output=True,
                              text=True, timeout=timeout, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        return f'{backend}: no answer in {timeout:g} s'
    if done.returncode == 0:
        return None
    lines = [x for x in done.stderr.strip().splitlines() if x.strip()]
    return f'{backend}: {lines[-1] if lines else f"exit code {done.returncode}"}'


def select_backend() -> str:
    """Return the OpenGL backend to render with (and set ``MUJOCO_GL`` to it); :class:`RenderUnavailable` if none.

    A ``MUJOCO_GL`` set by the user is used as it is (``egl`` or ``osmesa``); the choice is made once per process.
    """
    if 'backend' in _CHOSEN:
        return _CHOSEN['backend']
    user = os.environ.get('MUJOCO_GL', '').strip().lower()
    if user:
        if user not in BACKENDS:
            raise RenderUnavailable(f'MUJOCO_GL={user!r}: headless rendering needs one of {", ".join(BACKENDS)}')
        _CHOSEN['backend'] = user
        return user
    reasons = []
    for backend in BACKENDS:
        why = probe(backend)
        if why is None:
            os.environ['MUJOCO_GL'] = backend
            _CHOSEN['backend'] = backend
            return backend
        reasons.append(why)
    raise RenderUnavailable(f'{INSTALL_HINT} ({"; ".join(reasons)})')


def context_class(backend: str) -> Any:
    """Return the ``GLContext`` class of ``backend`` ('egl' or 'osmesa')."""
    plat = os.environ.get('PYOPENGL_PLATFORM')
    if plat and plat.lower() != backend:
        raise RenderUnavailable(f'PYOPENGL_PLATFORM={plat!r} conflicts with the {backend} backend: unset it')
    try:
        if backend == 'egl':
            from mujoco.egl import GLContext
        elif backend == 'osmesa':
            from mujoco.osmesa import GLContext
        else:
            raise RenderUnavailable(f'unknown backend {backend!r}; use one of {", ".join(BACKENDS)}')
    except ImportError as e:
        raise RenderUnavailable(f'{backend}: {e}; {INSTALL_HINT}') from None
    return GLContext


class OffscreenRenderer:
    """RGB images of a MuJoCo model, offscreen, with extra scene geoms and text overlays.

    ``model`` is changed (its offscreen buffer size): pass a copy, not a simulator's model.
    """

    def __init__(self, model: Any, width: int, height: int, backend: Optional[str] = None) -> None:
        import mujoco
        self._mj = mujoco
        self.model, self.width, self.height = model, int(width), int(height)
        self.backend = backend or select_backend()
        vis = model.vis.global_
        vis.offwidth, vis.offheight = max(vis.offwidth, self.width), max(vis.offheight, self.height)
        self.gl = context_class(self.backend)(self.width, self.height)
        self.gl.make_current()
        scale = mujoco.mjtFontScale.mjFONTSCALE_150 if self.width >= 1200 else mujoco.mjtFontScale.mjFONTSCALE_100
        self.con = mujoco.MjrContext(model, scale)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.con)
        self.scene = mujoco.MjvScene(model, maxgeom=4000)
        self.opt = mujoco.MjvOption()
        self.pert = mujoco.MjvPerturb()
        self.camera = mujoco.MjvCamera()
        self.rect = mujoco.MjrRect(0, 0, self.width, self.height)
        self._rgb = np.zeros((self.height, self.width, 3), dtype=np.uint8)

    def render(self, data: Any, decorate: Optional[Callable[[Any], None]] = None,
               overlays: Iterable[Overlay] = ()) -> np.ndarray:
        """Return the image (height, width, 3) of ``data``; ``decorate(scene)`` adds geoms before drawing.

        ``overlays``: (grid position, left text, right text) tuples drawn with ``mjr_overlay``.
        """
        mj = self._mj
        self.gl.make_current()
        mj.mjv_updateScene(self.model, data, self.opt, self.pert, self.camera, mj.mjtCatBit.mjCAT_ALL, self.scene)
        if decorate is not None:
            decorate(self.scene)
        mj.mjr_render(self.rect, self.scene, self.con)
        for grid, left, right in overlays:
            mj.mjr_overlay(mj.mjtFont.mjFONT_NORMAL, grid, self.rect, left, right, self.con)
        mj.mjr_readPixels(self._rgb, None, self.rect, self.con)
        return np.flipud(self._rgb).copy()

    def close(self) -> None:
        """Free the OpenGL resources (idempotent)."""
        if self.con is not None:
            self.gl.make_current()
            self.con.free()
            self.con = None
            self.gl.free()

    def __enter__(self) -> 'OffscreenRenderer':
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def add_geom(scene: Any, kind: Any, size: ArrayLike, pos: ArrayLike, rgba: ArrayLike,
             mat: Optional[ArrayLike] = None) -> None:
    """Append a decoration geom to ``scene`` (ignored when the scene is full)."""
    import mujoco
    if scene.ngeom >= scene.maxgeom:
        return
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(g, kind, np.asarray(size, dtype=float), np.asarray(pos, dtype=float),
                        np.eye(3).ravel() if mat is None else np.asarray(mat, dtype=float).ravel(),
                        np.asarray(rgba, dtype=np.float32))
    scene.ngeom += 1
