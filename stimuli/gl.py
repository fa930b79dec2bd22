"""Headless OpenGL: pyrender on OSMesa (CPU) or EGL (GPU), drawing the avatar shader, anti-aliased.

Pick the platform with ``STIMULI_GL=osmesa|egl``; by default EGL is used when an
NVIDIA device node exists, otherwise OSMesa. This module must be imported before
anything else imports PyOpenGL, because PyOpenGL fixes its platform on first import.

Anti-aliasing is 4x MSAA in a framebuffer of our own, resolved by a blit into the
default framebuffer (on OSMesa that is the memory the pixels are read from), which on
llvmpipe gave the best edges per millisecond (README, "The picture").
"""
import os
from pathlib import Path

import numpy as np


def choose_platform() -> str:
    chosen = os.environ.get("STIMULI_GL") or os.environ.get("PYOPENGL_PLATFORM")
    if chosen:
        return chosen
    return "egl" if Path("/dev/nvidia0").exists() else "osmesa"


os.environ.setdefault("PYOPENGL_PLATFORM", choose_platform())

import pyrender  # noqa: E402
from OpenGL import GL  # noqa: E402
from pyrender.shader_program import ShaderProgram  # noqa: E402

SHADER_DIR = Path(__file__).with_name("shaders")
# name: (multisamples, supersampling factor) of the framebuffer drawn into
ANTIALIAS = {"msaa4": (4, 1), "msaa2": (2, 1), "ssaa2": (0, 2), "none": (0, 1)}


class AvatarShaderCache:
    """Stands in for pyrender's ShaderProgramCache and always hands out the avatar shader.

    pyrender keys its own cache on ``OpenGL.contextdata.getContext()``, which on OSMesa
    returns a new, never-equal handle on every call, so it compiles a new program for
    every draw of every frame (hundreds of MB a second). One program per set of
    attribute locations is all this scene needs.
    """

    def __init__(self, uniforms: dict):
        self.uniforms = uniforms
        self._programs = {}

    def get_program(self, vertex_shader, fragment_shader, geometry_shader=None, defines=None):
        key = tuple(sorted((defines or {}).items()))
        if key not in self._programs:
            self._programs[key] = ShaderProgram(
                vertex_shader=str(SHADER_DIR / "avatar.vert"),
                fragment_shader=str(SHADER_DIR / "avatar.frag"),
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
    def program_count(self) -> int:
        return len(self._programs)


class FrameRenderer:
    """Renders a pyrender scene to RGBA pixels with the avatar shader."""

    def __init__(self, width: int, height: int, uniforms: dict, antialias: str = "msaa4"):
        if antialias not in ANTIALIAS:
            raise ValueError(f"antialias must be one of {', '.join(ANTIALIAS)}, not {antialias!r}")
        self.width, self.height, self.antialias = width, height, antialias
        samples, self.scale = ANTIALIAS[antialias]
        self._offscreen = pyrender.OffscreenRenderer(width, height)
        self.shaders = AvatarShaderCache(uniforms)
        renderer = self._offscreen._renderer
        renderer._program_cache = self.shaders
        self._osmesa_buffer = getattr(self._offscreen._platform, "_buffer", None)
        self._vertex_data = None
        self._msaa = None
        if antialias != "none":
            self._offscreen._platform.make_current()
            self._msaa = _framebuffer(width * self.scale, height * self.scale, samples)
            renderer._configure_forward_pass_viewport = self._bind_own_framebuffer

    def _bind_own_framebuffer(self, flags):
        GL.glBindFramebuffer(GL.GL_DRAW_FRAMEBUFFER, self._msaa[0])
        GL.glViewport(0, 0, self.width * self.scale, self.height * self.scale)
        GL.glEnable(GL.GL_DEPTH_TEST)
        GL.glDepthMask(GL.GL_TRUE)
        GL.glDepthFunc(GL.GL_LESS)
        GL.glDepthRange(0.0, 1.0)

    @property
    def platform(self) -> str:
        return os.environ["PYOPENGL_PLATFORM"]

    def render_bottom_up(self, scene) -> np.ndarray:
        """(H, W, 4) uint8 RGBA, bottom row first, as GL leaves them: a view valid until the next render.

        Only the colour is read (pyrender's own readback also reads and linearises
        depth), and on OSMesa the pixels are already in memory.
        """
        self._offscreen._platform.make_current()
        renderer = self._offscreen._renderer
        renderer.viewport_width, renderer.viewport_height = self.width * self.scale, self.height * self.scale
        renderer.render(scene, pyrender.RenderFlags.FLAT)
        if self._msaa is not None:
            GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, self._msaa[0])
            GL.glBindFramebuffer(GL.GL_DRAW_FRAMEBUFFER, 0)
            GL.glBlitFramebuffer(0, 0, self.width * self.scale, self.height * self.scale, 0, 0, self.width,
                                 self.height, GL.GL_COLOR_BUFFER_BIT, GL.GL_LINEAR if self.scale > 1 else GL.GL_NEAREST)
        GL.glFinish()
        if self._osmesa_buffer is not None:
            return np.asarray(self._osmesa_buffer)
        GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, 0)
        pixels = GL.glReadPixels(0, 0, self.width, self.height, GL.GL_RGBA, GL.GL_UNSIGNED_BYTE)
        return np.frombuffer(pixels, np.uint8).reshape(self.height, self.width, 4)

    def update_vertices(self, primitive, positions: np.ndarray, normals: np.ndarray):
        """Overwrites a primitive's vertex buffer in place (pyrender interleaves position, normal, colour)."""
        if self._vertex_data is None:
            columns = 10 if primitive.color_0 is not None else 6
            self._vertex_data = np.empty((len(positions), columns), np.float32)
            if columns == 10:
                self._vertex_data[:, 6:] = primitive.color_0
        data = self._vertex_data
        data[:, :3] = positions
        data[:, 3:6] = normals
        self._offscreen._platform.make_current()
        GL.glBindBuffer(GL.GL_ARRAY_BUFFER, primitive._buffers[0])
        GL.glBufferSubData(GL.GL_ARRAY_BUFFER, 0, data.nbytes, data)

    def close(self):
        if self._offscreen is not None:
            if self._msaa is not None:
                self._offscreen._platform.make_current()
                GL.glDeleteFramebuffers(1, [self._msaa[0]])
                GL.glDeleteRenderbuffers(2, list(self._msaa[1:]))
                self._msaa = None
            self._offscreen.delete()
            self._offscreen = None


def _framebuffer(width, height, samples):
    """A framebuffer of our own (multisampled when samples > 0): (framebuffer, colour, depth) names."""
    colour, depth = GL.glGenRenderbuffers(2)
    GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, colour)
    GL.glRenderbufferStorageMultisample(GL.GL_RENDERBUFFER, samples, GL.GL_RGBA8, width, height)
    GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, depth)
    GL.glRenderbufferStorageMultisample(GL.GL_RENDERBUFFER, samples, GL.GL_DEPTH_COMPONENT24, width, height)
    framebuffer = GL.glGenFramebuffers(1)
    GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, framebuffer)
    GL.glFramebufferRenderbuffer(GL.GL_FRAMEBUFFER, GL.GL_COLOR_ATTACHMENT0, GL.GL_RENDERBUFFER, colour)
    GL.glFramebufferRenderbuffer(GL.GL_FRAMEBUFFER, GL.GL_DEPTH_ATTACHMENT, GL.GL_RENDERBUFFER, depth)
    status = GL.glCheckFramebufferStatus(GL.GL_FRAMEBUFFER)
    GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, 0)
    if status != GL.GL_FRAMEBUFFER_COMPLETE:
        raise RuntimeError(f"multisample framebuffer incomplete (status {status:#x})")
    return framebuffer, colour, depth
