"""Render targets: descriptors (pure data) and a pool that allocates them lazily.

A pass declares the descriptors of the targets it writes (Pass.targets); the frame plan collects
those that running passes use; the pool allocates a texture for a descriptor only when a running
pass needs it and releases it when the plan has not used it for KEEP_FRAMES frames (a drag whose
frames alternate between moving and still would otherwise free and reallocate the motion targets
every other frame). Framebuffers over pool textures are cached and released with them.

Sizes: a target is a scale of the *render* size (the default), a scale of the *output* size (what
the caller asked for; the present pass writes it), a fixed size, or one texel per tile. A resize
releases only the targets whose size depends on the size that changed. Layers make a 2D array
texture, mip levels a mip chain. A `persistent` target keeps its contents across frames: its
writer records what they were made from (`mark_current`) and skips the work while that holds.
"""

from __future__ import annotations

from dataclasses import dataclass

import moderngl
import numpy as np

from viewer.render.gpu.gl_raw import GL_DEPTH_COMPONENT32F, attach_depth_stencil, make_depth_float32, make_depth_stencil

KEEP_FRAMES = 8  # plans (frames) a dropped target stays allocated, ready to be taken up again


@dataclass(frozen=True)
class Format:
    """One moderngl dtype: bytes per channel, the numpy dtype a read-back gives, the GL name."""

    bytes: int
    numpy: type
    suffix: str


# moderngl dtype -> Format; the one table that the memory report and read-back both use.
FORMATS = {
    "f1": Format(1, np.uint8, "8"),
    "u1": Format(1, np.uint8, "8UI"),
    "nu2": Format(2, np.uint16, "16"),
    "f2": Format(2, np.float16, "16F"),
    "u2": Format(2, np.uint16, "16UI"),
    "f4": Format(4, np.float32, "32F"),
    "u4": Format(4, np.uint32, "32UI"),
    "i4": Format(4, np.int32, "32I"),
}

RENDER_SIZE, OUTPUT_SIZE = "render", "output"  # what a target's size follows


@dataclass(frozen=True)
class TargetDesc:
    components: int
    dtype: str  # a key of FORMATS
    depth: bool = False
    scale: float = 1.0  # of the size it follows (`relative_to`)
    internal_format: int | None = None
    bytes_override: int | None = None  # packed formats (e.g. RGB10A2 is 4 bytes for 4 channels)
    tile: int = 0  # one texel per tile x tile pixels of the render size (rounded up)
    relative_to: str = RENDER_SIZE  # RENDER_SIZE or OUTPUT_SIZE
    fixed: tuple[int, int] | None = None  # a size of its own, whatever the frame's size
    layers: int = 1  # > 1: a 2D array texture
    mips: int = 1  # mip levels, base included
    persistent: bool = False  # contents kept across frames (see TargetPool.is_current)
    stencil: bool = False  # a depth target with 8 stencil bits packed in (the feature mask)

    @property
    def bytes_per_pixel(self) -> int:
        if self.bytes_override is not None:
            return self.bytes_override
        if self.depth:  # DEPTH_COMPONENT24 is stored in 32 bits, as is DEPTH_COMPONENT32F; with a
            # stencil, 24 + 8 bits, and float 32 + 8 stored in 64 (as drivers keep it)
            return 8 if self.stencil and self.internal_format == GL_DEPTH_COMPONENT32F else 4
        return self.components * FORMATS[self.dtype].bytes

    @property
    def format_name(self) -> str:
        if self.depth:
            return ("DEPTH32F" if self.internal_format == GL_DEPTH_COMPONENT32F else "DEPTH24") + ("_STENCIL8" if self.stencil else "")
        return "RGBA"[: self.components] + FORMATS[self.dtype].suffix

    def follows(self) -> str | None:
        """Which frame size this target's size depends on (None for a fixed size)."""
        return None if self.fixed is not None else self.relative_to

    def size_for(self, render_size: tuple[int, int], output_size: tuple[int, int] | None = None) -> tuple[int, int]:
        if self.fixed is not None:
            return int(self.fixed[0]), int(self.fixed[1])
        w, h = (output_size or render_size) if self.relative_to == OUTPUT_SIZE else render_size
        if self.tile:
            return -(-w // self.tile), -(-h // self.tile)
        return max(1, int(round(w * self.scale))), max(1, int(round(h * self.scale)))

    def bytes_at(self, render_size: tuple[int, int], output_size: tuple[int, int] | None = None) -> int:
        w, h = self.size_for(render_size, output_size)
        total = 0
        for _ in range(max(self.mips, 1)):
            total += w * h
            w, h = max(1, w // 2), max(1, h // 2)
        return total * self.layers * self.bytes_per_pixel


class TargetPool:
    """Owns every render-target texture and framebuffer of a renderer."""

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        self.render_size = (1, 1)
        self.output_size = (1, 1)
        self._textures: dict[str, tuple[TargetDesc, moderngl.Texture]] = {}
        self._fbos: dict[tuple, moderngl.Framebuffer] = {}
        self._current: dict[str, object] = {}  # persistent target -> what its contents were made from
        # Targets the plan dropped, kept for KEEP_FRAMES realize() calls: name -> (desc, texture,
        # the call that dropped it). Not `has()`: nothing reads them until a plan takes them up again.
        self._parked: dict[str, tuple[TargetDesc, moderngl.Texture, int]] = {}
        self._realized = 0

    @property
    def frame_size(self) -> tuple[int, int]:
        return self.render_size

    def resize(self, render_size: tuple[int, int], output_size: tuple[int, int] | None = None) -> None:
        """New frame sizes: the targets that follow a size that changed are released."""
        output_size = output_size or render_size
        changed = {RENDER_SIZE} if render_size != self.render_size else set()
        if output_size != self.output_size:
            changed.add(OUTPUT_SIZE)
        self.render_size, self.output_size = render_size, output_size
        for name in [n for n, (d, _) in self._textures.items() if d.follows() in changed]:
            self._release(name)
        for name in [n for n, (d, _, _) in self._parked.items() if d.follows() in changed]:
            self._release_parked(name)

    def texture(self, name: str) -> moderngl.Texture:
        return self._textures[name][1]

    def has(self, name: str) -> bool:
        return name in self._textures

    def names(self) -> list[str]:
        return list(self._textures)

    def realize(self, targets: dict[str, TargetDesc]) -> None:
        """Allocate what `targets` lists and is missing; release what it no longer lists, but keep
        persistent targets that it merely leaves out (their contents are dear to make again)."""
        self._realized += 1
        for name in list(self._textures):
            desc, tex = self._textures[name]
            wanted = targets.get(name)
            if wanted == desc or (wanted is None and desc.persistent):
                continue
            if wanted is None:  # dropped: parked for a few frames, in case the next plans want it back
                del self._textures[name]
                self._current.pop(name, None)
                self._parked[name] = (desc, tex, self._realized)
            else:
                self._release(name)
        for name, desc in targets.items():
            if name not in self._textures:
                parked = self._parked.get(name)
                if parked is not None and parked[0] == desc:
                    del self._parked[name]
                    self._textures[name] = (desc, parked[1])
                else:
                    if parked is not None:
                        self._release_parked(name)
                    self._textures[name] = (desc, self._allocate(desc))
        for name in [n for n, (_, _, since) in self._parked.items() if self._realized - since >= KEEP_FRAMES]:
            self._release_parked(name)

    # ---- persistent contents ------------------------------------------------------------
    def is_current(self, name: str, key) -> bool:
        """Whether a persistent target still holds what it was made from `key`."""
        return self.has(name) and name in self._current and self._current[name] == key

    def mark_current(self, name: str, key) -> None:
        self._current[name] = key

    # ---- GL objects -----------------------------------------------------------------------
    def _allocate(self, desc: TargetDesc) -> moderngl.Texture:
        size = desc.size_for(self.render_size, self.output_size)
        if desc.depth:
            tex = self.ctx.depth_texture(size)
            tex.compare_func = ""  # sample it as plain values, not as a shadow comparison
            if desc.stencil:
                make_depth_stencil(tex, float32=desc.internal_format == GL_DEPTH_COMPONENT32F)
            elif desc.internal_format == GL_DEPTH_COMPONENT32F:
                make_depth_float32(tex)
        elif desc.layers > 1:
            tex = self.ctx.texture_array((*size, desc.layers), desc.components, dtype=desc.dtype)
        else:
            kw = {"internal_format": desc.internal_format} if desc.internal_format else {}
            tex = self.ctx.texture(size, desc.components, dtype=desc.dtype, **kw)
        if desc.mips > 1:
            tex.build_mipmaps(0, desc.mips - 1)
        tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
        tex.repeat_x = tex.repeat_y = False
        return tex

    def framebuffer(self, colors: tuple[str, ...], depth: str | None = None) -> moderngl.Framebuffer:
        key = (colors, depth, tuple(self.texture(n).glo for n in colors), self.texture(depth).glo if depth else None)
        fbo = self._fbos.get(key)
        if fbo is None:
            fbo = self.ctx.framebuffer([self.texture(n) for n in colors], self.texture(depth) if depth else None)
            if depth and self._textures[depth][0].stencil:  # moderngl attaches depth only
                attach_depth_stencil(fbo, self.texture(depth))
            self._fbos[key] = fbo
        return fbo

    def _release(self, name: str) -> None:
        _, tex = self._textures.pop(name)
        self._current.pop(name, None)
        self._release_texture(tex)

    def _release_parked(self, name: str) -> None:
        self._release_texture(self._parked.pop(name)[1])

    def _release_texture(self, tex: moderngl.Texture) -> None:
        """A texture and every cached framebuffer that attaches it."""
        doomed = [k for k in self._fbos if tex.glo in k[2] or k[3] == tex.glo]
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
        for name in list(self._parked):
            self._release_parked(name)

    @property
    def counts(self) -> dict[str, int]:
        return {"textures": len(self._textures), "framebuffers": len(self._fbos)}


def read_target(tex: moderngl.Texture, desc: TargetDesc) -> np.ndarray:
    """A target as stored: (H, W, C) (or (H, W) for one channel), row 0 = top."""
    if desc.depth:
        dtype, comps = np.float32, 1
    else:
        dtype, comps = FORMATS[desc.dtype].numpy, desc.components
    data = np.frombuffer(tex.read(alignment=1), dtype=dtype)
    w, h = tex.size
    arr = data.reshape(h, w, comps)[::-1]
    return np.ascontiguousarray(arr[..., 0] if comps == 1 else arr)
