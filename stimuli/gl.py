"""Headless OpenGL: pyrender on OSMesa (CPU) or EGL (GPU), drawing the avatar shader, anti-aliased.

Pick the platform with ``STIMULI_GL=osmesa|egl``; by default EGL is used when an
NVIDIA device node exists, otherwise OSMesa. This module must be imported before
anything else imports PyOpenGL, because PyOpenGL fixes its platform on first import.

Anti-aliasing is by default a numpy pass that softens hard edges (``soften_edges``): on
llvmpipe it halves the edge error for 1-2 ms a frame, while MSAA (our own multisampled
framebuffer, resolved by a blit into the default one), supersampling or an FXAA shader
pass cost 6-19 ms; ``bench/render_clip.py --antialias`` compares them.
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
# name: (multisamples, supersampling factor) of the framebuffer drawn into; "edges" and "fxaa" are post-processes
ANTIALIAS = {"edges": (0, 1), "fxaa": (0, 1), "msaa4": (4, 1), "msaa2": (2, 1), "ssaa2": (0, 2), "ssaa4": (0, 4),
             "none": (0, 1)}


class AvatarShaderCache:
    """Stands in for pyrender's ShaderProgramCache and always hands out the avatar shader.

    pyrender keys its own cache on ``OpenGL.contextdata.getContext()``, which on OSMesa
    returns a new, never-equal handle on every call, so it compiles a new program for
    every draw of every frame (hundreds of MB a second). One program per set of
    attribute locations is all this scene needs.
    """

    def __init__(self, uniforms: dict):
        self.uniforms = uniforms
        self._programs: dict[tuple, ShaderProgram] = {}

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


class FrameRenderer:
    """Renders a pyrender scene to RGBA pixels with the avatar shader."""

    def __init__(self, width: int, height: int, uniforms: dict, antialias: str = "edges"):
        if antialias not in ANTIALIAS:
            raise ValueError(f"antialias must be one of {', '.join(ANTIALIAS)}, not {antialias!r}")
        self.width, self.height, self.antialias = width, height, antialias
        samples, self.scale = ANTIALIAS[antialias]
        self._offscreen = pyrender.OffscreenRenderer(width, height)
        self.shaders = AvatarShaderCache(uniforms)
        renderer = self._offscreen._renderer
        renderer._program_cache = self.shaders
        self._osmesa_buffer = getattr(self._offscreen._platform, "_buffer", None)
        self._vertex_data: np.ndarray | None = None
        self._msaa: tuple[int, int, int] | None = None  # framebuffer, colour, depth
        self._fxaa: _FxaaPass | None = None
        self._offscreen._platform.make_current()
        if antialias == "fxaa":
            self._msaa = _texture_framebuffer(width, height)
            self._fxaa = _FxaaPass(width, height)
        elif antialias not in ("none", "edges"):
            self._msaa = _framebuffer(width * self.scale, height * self.scale, samples)
        if self._msaa is not None:
            renderer._configure_forward_pass_viewport = self._bind_own_framebuffer

    def _bind_own_framebuffer(self, flags):
        assert self._msaa is not None  # only installed with a framebuffer of our own
        GL.glBindFramebuffer(GL.GL_DRAW_FRAMEBUFFER, self._msaa[0])
        GL.glViewport(0, 0, self.width * self.scale, self.height * self.scale)
        GL.glEnable(GL.GL_DEPTH_TEST)
        GL.glDepthMask(GL.GL_TRUE)
        GL.glDepthFunc(GL.GL_LESS)
        GL.glDepthRange(0.0, 1.0)

    @property
    def platform(self) -> str:
        return os.environ["PYOPENGL_PLATFORM"]

    def render_bottom_up(self, scene, columns: tuple[tuple[int, int], ...] | None = None) -> np.ndarray:
        """(H, W, 4) uint8 RGBA, bottom row first, as GL leaves them: a view valid until the next render.

        columns : where anything can have been drawn, for the edge softening (``soften_edges``).

        Only the colour is read (pyrender's own readback also reads and linearises
        depth), and on OSMesa the pixels are already in memory.
        """
        self._offscreen._platform.make_current()
        renderer = self._offscreen._renderer
        renderer.viewport_width, renderer.viewport_height = self.width * self.scale, self.height * self.scale
        renderer.render(scene, pyrender.RenderFlags.FLAT)
        if self._fxaa is not None and self._msaa is not None:
            self._fxaa.draw(self._msaa[1])
        elif self._msaa is not None:
            GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, self._msaa[0])
            GL.glBindFramebuffer(GL.GL_DRAW_FRAMEBUFFER, 0)
            GL.glBlitFramebuffer(0, 0, self.width * self.scale, self.height * self.scale, 0, 0, self.width,
                                 self.height, GL.GL_COLOR_BUFFER_BIT, GL.GL_LINEAR if self.scale > 1 else GL.GL_NEAREST)
        GL.glFinish()
        if self._osmesa_buffer is not None:
            pixels = np.asarray(self._osmesa_buffer)
        else:
            GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, 0)
            raw = GL.glReadPixels(0, 0, self.width, self.height, GL.GL_RGBA, GL.GL_UNSIGNED_BYTE)
            pixels = np.frombuffer(raw, np.uint8).reshape(self.height, self.width, 4).copy()
        if self.antialias == "edges":
            soften_edges(pixels, columns)
        return pixels

    def update_vertices(self, primitive, positions: np.ndarray, normals: np.ndarray):
        """Overwrites the first K vertices of a primitive's vertex buffer in place (pyrender interleaves
        position, normal, colour); the rest keep what they were given.

        positions, normals : (K, 3) float32
        """
        data = self._vertex_data
        if data is None or len(data) != len(positions):
            data = self._vertex_data = np.empty((len(positions), 10 if primitive.color_0 is not None else 6),
                                                np.float32)
            if primitive.color_0 is not None:
                data[:, 6:] = primitive.color_0[:len(positions)]
        data[:, :3] = positions
        data[:, 3:6] = normals
        self._offscreen._platform.make_current()
        GL.glBindBuffer(GL.GL_ARRAY_BUFFER, primitive._buffers[0])
        GL.glBufferSubData(GL.GL_ARRAY_BUFFER, 0, data.nbytes, data)

    def close(self):
        if self._offscreen is not None:
            self._offscreen._platform.make_current()
            if self._fxaa is not None and self._msaa is not None:
                self._fxaa.delete()
                GL.glDeleteTextures(1, [self._msaa[1]])
                GL.glDeleteRenderbuffers(1, [self._msaa[2]])
                GL.glDeleteFramebuffers(1, [self._msaa[0]])
            elif self._msaa is not None:
                GL.glDeleteFramebuffers(1, [self._msaa[0]])
                GL.glDeleteRenderbuffers(2, list(self._msaa[1:]))
            self._msaa = self._fxaa = None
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


def _texture_framebuffer(width, height):
    """A framebuffer whose colour is a texture a post-process pass can sample: (framebuffer, texture, depth)."""
    texture = GL.glGenTextures(1)
    GL.glBindTexture(GL.GL_TEXTURE_2D, texture)
    GL.glTexImage2D(GL.GL_TEXTURE_2D, 0, GL.GL_RGBA8, width, height, 0, GL.GL_RGBA, GL.GL_UNSIGNED_BYTE, None)
    for name, value in ((GL.GL_TEXTURE_MIN_FILTER, GL.GL_LINEAR), (GL.GL_TEXTURE_MAG_FILTER, GL.GL_LINEAR),
                        (GL.GL_TEXTURE_WRAP_S, GL.GL_CLAMP_TO_EDGE), (GL.GL_TEXTURE_WRAP_T, GL.GL_CLAMP_TO_EDGE)):
        GL.glTexParameteri(GL.GL_TEXTURE_2D, name, value)
    depth = GL.glGenRenderbuffers(1)
    GL.glBindRenderbuffer(GL.GL_RENDERBUFFER, depth)
    GL.glRenderbufferStorage(GL.GL_RENDERBUFFER, GL.GL_DEPTH_COMPONENT24, width, height)
    framebuffer = GL.glGenFramebuffers(1)
    GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, framebuffer)
    GL.glFramebufferTexture2D(GL.GL_FRAMEBUFFER, GL.GL_COLOR_ATTACHMENT0, GL.GL_TEXTURE_2D, texture, 0)
    GL.glFramebufferRenderbuffer(GL.GL_FRAMEBUFFER, GL.GL_DEPTH_ATTACHMENT, GL.GL_RENDERBUFFER, depth)
    status = GL.glCheckFramebufferStatus(GL.GL_FRAMEBUFFER)
    GL.glBindFramebuffer(GL.GL_FRAMEBUFFER, 0)
    if status != GL.GL_FRAMEBUFFER_COMPLETE:
        raise RuntimeError(f"post-process framebuffer incomplete (status {status:#x})")
    return framebuffer, texture, depth


class _FxaaPass:
    """Draws a texture into the default framebuffer through the FXAA shader (one screen-covering triangle)."""

    def __init__(self, width, height):
        self.program = ShaderProgram(str(SHADER_DIR / "fxaa.vert"), str(SHADER_DIR / "fxaa.frag"))
        self.program._add_to_context()
        self.vao = GL.glGenVertexArrays(1)
        self.width, self.height = width, height

    def draw(self, texture):
        GL.glBindFramebuffer(GL.GL_DRAW_FRAMEBUFFER, 0)
        GL.glViewport(0, 0, self.width, self.height)
        GL.glDisable(GL.GL_DEPTH_TEST)
        self.program._bind()
        GL.glActiveTexture(GL.GL_TEXTURE0)
        GL.glBindTexture(GL.GL_TEXTURE_2D, texture)
        self.program.set_uniform("frame", 0)
        self.program.set_uniform("texel", np.array([1.0 / self.width, 1.0 / self.height]))
        GL.glBindVertexArray(self.vao)
        GL.glDrawArrays(GL.GL_TRIANGLES, 0, 3)
        GL.glBindVertexArray(0)
        self.program._unbind()
        GL.glEnable(GL.GL_DEPTH_TEST)

    def delete(self):
        GL.glDeleteVertexArrays(1, [self.vao])
        self.program.delete()


EDGE_CONTRAST = 24  # green-channel step (of 255) that counts as an edge


def soften_edges(pixels: np.ndarray, columns: tuple[tuple[int, int], ...] | None = None) -> None:
    """Blends each pixel on a hard edge a quarter of the way towards its neighbour across the edge, in place.

    pixels : (H, W, 4) uint8, C-contiguous. columns : half-open column ranges (lo, hi) outside which
    nothing was drawn (default: the whole width). Only the few edge pixels are touched.
    """
    if not pixels.flags.c_contiguous:
        raise ValueError("soften_edges needs C-contiguous pixels (it rewrites them through a flat view)")
    width = pixels.shape[1]
    whole = pixels.reshape(-1).view(np.uint32)  # one pixel per item, so an edge's pixels move in one gather
    for lo, hi in columns or ((0, width),):
        green = pixels[:, lo:hi, 1].astype(np.int16)
        band = hi - lo
        for step, axis in ((green[:, 1:] - green[:, :-1], 1), (green[1:] - green[:-1], 0)):
            np.abs(step, out=step)
            rows, cols = np.divmod(np.flatnonzero(step > EDGE_CONTRAST), band - 1 if axis == 1 else band)
            first = rows * width + lo + cols
            second = first + (1 if axis == 1 else width)
            a, b = (whole[k].view(np.uint8).astype(np.uint16) for k in (first, second))
            total = a + b
            whole[first] = ((total + 2 * a) >> 2).astype(np.uint8).view(np.uint32)
            whole[second] = ((total + 2 * b) >> 2).astype(np.uint8).view(np.uint32)
