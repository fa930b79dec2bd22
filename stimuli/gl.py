"""Headless OpenGL: pyrender on OSMesa (CPU) or EGL (GPU), drawing the mannequin shader.

Pick the platform with ``STIMULI_GL=osmesa|egl``; by default EGL is used when an
NVIDIA device node exists, otherwise OSMesa. This module must be imported before
anything else imports PyOpenGL, because PyOpenGL fixes its platform on first import.
"""
import os
from pathlib import Path

import numpy as np


def choose_platform():
    chosen = os.environ.get("STIMULI_GL") or os.environ.get("PYOPENGL_PLATFORM")
    if chosen:
        return chosen
    return "egl" if Path("/dev/nvidia0").exists() else "osmesa"


os.environ.setdefault("PYOPENGL_PLATFORM", choose_platform())

import pyrender  # noqa: E402
from OpenGL import GL  # noqa: E402
from pyrender.shader_program import ShaderProgram  # noqa: E402

SHADER_DIR = Path(__file__).with_name("shaders")


class MannequinShaderCache:
    """Stands in for pyrender's ShaderProgramCache and always hands out the mannequin shader.

    pyrender keys its own cache on ``OpenGL.contextdata.getContext()``, which on OSMesa
    returns a new, never-equal handle on every call, so it compiles a new program for
    every draw of every frame (hundreds of MB a second). One program per set of
    attribute locations is all this scene needs.
    """

    def __init__(self, uniforms):
        self.uniforms = uniforms
        self._programs = {}

    def get_program(self, vertex_shader, fragment_shader, geometry_shader=None, defines=None):
        key = tuple(sorted((defines or {}).items()))
        if key not in self._programs:
            self._programs[key] = ShaderProgram(
                vertex_shader=str(SHADER_DIR / "mannequin.vert"),
                fragment_shader=str(SHADER_DIR / "mannequin.frag"),
                geometry_shader=None,
                defines=dict(defines or {}),
            )
        program = self._programs[key]
        if not program._in_context():
            program._add_to_context()
        program._bind()
        for name, value in self.uniforms.items():
            program.set_uniform(name, value)
        return program

    def clear(self):
        for program in self._programs.values():
            program.delete()
        self._programs = {}

    @property
    def program_count(self):
        return len(self._programs)


class FrameRenderer:
    """Renders a pyrender scene to RGBA pixels with the mannequin shader."""

    def __init__(self, width, height, uniforms):
        self.width, self.height = width, height
        self._offscreen = pyrender.OffscreenRenderer(width, height)
        self.shaders = MannequinShaderCache(uniforms)
        self._offscreen._renderer._program_cache = self.shaders
        self._osmesa_buffer = getattr(self._offscreen._platform, "_buffer", None)

    @property
    def platform(self):
        return os.environ["PYOPENGL_PLATFORM"]

    def render_bottom_up(self, scene):
        """RGBA pixels, bottom row first, as GL leaves them: a view valid until the next render.

        Only the colour is read (pyrender's own readback also reads and linearises
        depth), and on OSMesa the pixels are already in memory.
        """
        self._offscreen._platform.make_current()
        renderer = self._offscreen._renderer
        renderer.viewport_width, renderer.viewport_height = self.width, self.height
        renderer.render(scene, pyrender.RenderFlags.FLAT)
        GL.glFinish()
        if self._osmesa_buffer is not None:
            return np.asarray(self._osmesa_buffer)
        GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, 0)
        pixels = GL.glReadPixels(0, 0, self.width, self.height, GL.GL_RGBA, GL.GL_UNSIGNED_BYTE)
        return np.frombuffer(pixels, np.uint8).reshape(self.height, self.width, 4)

    def update_vertices(self, primitive, positions, normals):
        """Overwrites a primitive's vertex buffer in place (pyrender interleaves position, normal)."""
        data = np.empty((len(positions), 6), np.float32)
        data[:, :3] = positions
        data[:, 3:] = normals
        self._offscreen._platform.make_current()
        GL.glBindBuffer(GL.GL_ARRAY_BUFFER, primitive._buffers[0])
        GL.glBufferSubData(GL.GL_ARRAY_BUFFER, 0, data.nbytes, data)

    def close(self):
        if self._offscreen is not None:
            self._offscreen.delete()
            self._offscreen = None
