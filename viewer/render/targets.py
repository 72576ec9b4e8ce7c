"""Render targets: descriptors (pure data) and a pool that allocates them lazily.

A pass names the targets it reads and writes; the frame plan turns those names into
descriptors; the pool allocates a texture for a descriptor only when a running pass needs it
and releases it when the plan drops it or the size changes. Framebuffers over pool textures
are cached and released with them.
"""

from __future__ import annotations

from dataclasses import dataclass

import moderngl

from viewer.render.gl_raw import GL_DEPTH_COMPONENT32F, make_depth_float32

_BYTES = {"f1": 1, "u1": 1, "i1": 1, "nu1": 1, "f2": 2, "u2": 2, "i2": 2, "nu2": 2, "ni2": 2, "f4": 4, "u4": 4, "i4": 4}
_NAMES = {"f1": "8", "nu2": "16", "f2": "16F", "f4": "32F", "u4": "32UI", "u1": "8UI"}


@dataclass(frozen=True)
class TargetDesc:
    components: int
    dtype: str  # moderngl dtype
    depth: bool = False
    scale: float = 1.0  # resolution relative to the frame
    internal_format: int | None = None
    bytes_override: int | None = None  # packed formats (e.g. RGB10A2 is 4 bytes for 4 channels)
    tile: int = 0  # one texel per tile x tile pixels (rounded up), e.g. per-tile light counts

    @property
    def bytes_per_pixel(self) -> int:
        if self.bytes_override is not None:
            return self.bytes_override
        if self.depth:
            return 4  # DEPTH_COMPONENT24 is stored in 32 bits, as is DEPTH_COMPONENT32F
        return self.components * _BYTES[self.dtype]

    @property
    def format_name(self) -> str:
        if self.depth:
            return "DEPTH32F" if self.internal_format == GL_DEPTH_COMPONENT32F else "DEPTH24"
        return "RGBA"[: self.components] + _NAMES.get(self.dtype, self.dtype)

    def size_for(self, frame_size: tuple[int, int]) -> tuple[int, int]:
        w, h = frame_size
        if self.tile:
            return -(-w // self.tile), -(-h // self.tile)
        return max(1, int(round(w * self.scale))), max(1, int(round(h * self.scale)))

    def bytes_at(self, frame_size: tuple[int, int]) -> int:
        w, h = self.size_for(frame_size)
        return w * h * self.bytes_per_pixel


class TargetPool:
    """Owns every render-target texture and framebuffer of a renderer."""

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        self.frame_size = (1, 1)
        self._textures: dict[str, tuple[TargetDesc, moderngl.Texture]] = {}
        self._fbos: dict[tuple, moderngl.Framebuffer] = {}

    def resize(self, size: tuple[int, int]) -> None:
        if size != self.frame_size:
            self.release_all()
            self.frame_size = size

    def texture(self, name: str) -> moderngl.Texture:
        return self._textures[name][1]

    def has(self, name: str) -> bool:
        return name in self._textures

    def names(self) -> list[str]:
        return list(self._textures)

    def realize(self, targets: dict[str, TargetDesc]) -> None:
        """Allocate what `targets` lists and is missing; release what it no longer lists."""
        for name in list(self._textures):
            desc, _ = self._textures[name]
            if targets.get(name) != desc:
                self._release(name)
        for name, desc in targets.items():
            if name not in self._textures:
                self._textures[name] = (desc, self._allocate(desc))

    def _allocate(self, desc: TargetDesc) -> moderngl.Texture:
        size = desc.size_for(self.frame_size)
        if desc.depth:
            tex = self.ctx.depth_texture(size)
            tex.compare_func = ""  # sample it as plain values, not as a shadow comparison
            if desc.internal_format == GL_DEPTH_COMPONENT32F:
                make_depth_float32(tex)
        else:
            kw = {"internal_format": desc.internal_format} if desc.internal_format else {}
            tex = self.ctx.texture(size, desc.components, dtype=desc.dtype, **kw)
        tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
        tex.repeat_x = tex.repeat_y = False
        return tex

    def framebuffer(self, colors: tuple[str, ...], depth: str | None = None) -> moderngl.Framebuffer:
        key = (colors, depth, tuple(self.texture(n).glo for n in colors), self.texture(depth).glo if depth else None)
        fbo = self._fbos.get(key)
        if fbo is None:
            fbo = self.ctx.framebuffer([self.texture(n) for n in colors], self.texture(depth) if depth else None)
            self._fbos[key] = fbo
        return fbo

    def _release(self, name: str) -> None:
        _, tex = self._textures.pop(name)
        doomed = [k for k in self._fbos if name in k[0] or k[1] == name]
        if doomed:
            # moderngl re-binds the last framebuffer it used when it makes a new one; if that one
            # was released, the re-bind of its dead name raises GL_INVALID_OPERATION. Park on the
            # default framebuffer (name 0) first.
            self.ctx.detect_framebuffer(0).use()
        for key in doomed:
            self._fbos.pop(key).release()
        tex.release()

    def release_all(self) -> None:
        for name in list(self._textures):
            self._release(name)

    @property
    def counts(self) -> dict[str, int]:
        return {"textures": len(self._textures), "framebuffers": len(self._fbos)}
