"""Draw Dear ImGui (imgui-bundle >= 1.92) with moderngl.

moderngl-window 3.1.1's imgui integration targets the pre-1.92 API (it calls
ImFontAtlas.get_tex_data_as_rgba32, which is gone) and crashes with imgui-bundle 1.93. Since
1.92 the backend owns textures: it sets `renderer_has_textures`, and every frame it creates,
updates and destroys the textures that ImGui lists (font atlas pages grow as new glyphs are
needed), storing its own texture id back with `set_tex_id`. Draw commands refer to textures
through `ImDrawCmd.tex_ref`. This module implements that lifecycle, after the C++ reference
backend imgui_impl_opengl3.cpp.
"""

from __future__ import annotations

import ctypes

import moderngl
import numpy as np
from imgui_bundle import imgui

VERTEX_SHADER = """
#version 330 core
uniform mat4 u_projection;
in vec2 in_position;
in vec2 in_uv;
in vec4 in_color;
out vec2 v_uv;
out vec4 v_color;
void main() {
    v_uv = in_uv;
    v_color = in_color;
    gl_Position = u_projection * vec4(in_position, 0.0, 1.0);
}
"""

FRAGMENT_SHADER = """
#version 330 core
uniform sampler2D u_texture;
in vec2 v_uv;
in vec4 v_color;
out vec4 out_color;
void main() {
    out_color = v_color * texture(u_texture, v_uv);
}
"""


class ImGuiRenderer:
    """Owns the GL objects for one ImGui context; call `render(imgui.get_draw_data())`."""

    def __init__(self, ctx: moderngl.Context):
        if not imgui.get_current_context():
            raise RuntimeError("create an ImGui context first")
        self.ctx = ctx
        io = imgui.get_io()
        io.backend_flags |= imgui.BackendFlags_.renderer_has_textures
        io.backend_flags |= imgui.BackendFlags_.renderer_has_vtx_offset
        max_size = int(ctx.info.get("GL_MAX_TEXTURE_SIZE", 8192))
        pio = imgui.get_platform_io()
        pio.renderer_texture_max_width = max_size
        pio.renderer_texture_max_height = max_size
        self.program = ctx.program(vertex_shader=VERTEX_SHADER, fragment_shader=FRAGMENT_SHADER)
        self.vbo = ctx.buffer(reserve=1 << 16, dynamic=True)
        self.ibo = ctx.buffer(reserve=1 << 16, dynamic=True)
        self.vao = self._make_vao()
        self.textures: dict[int, moderngl.Texture] = {}  # ImTextureID -> texture

    def _make_vao(self) -> moderngl.VertexArray:
        assert imgui.VERTEX_SIZE == 20 and imgui.VERTEX_BUFFER_UV_OFFSET == 8 and imgui.VERTEX_BUFFER_COL_OFFSET == 16
        return self.ctx.vertex_array(self.program, [(self.vbo, "2f 2f 4f1", "in_position", "in_uv", "in_color")],
                                     index_buffer=self.ibo, index_element_size=imgui.INDEX_SIZE)

    # ---- textures (the 1.92 lifecycle) -------------------------------------------------
    def update_textures(self) -> None:
        for tex in imgui.get_platform_io().textures:
            if tex.status != imgui.ImTextureStatus.ok:
                self._update_texture(tex)

    def _update_texture(self, tex: imgui.ImTextureData) -> None:
        status = tex.status
        if status == imgui.ImTextureStatus.want_create:
            if tex.format != imgui.ImTextureFormat.rgba32:
                raise RuntimeError("the ImGui renderer expects RGBA32 textures")
            t = self.ctx.texture((tex.width, tex.height), 4, self._pixels(tex).tobytes())
            t.filter = (moderngl.LINEAR, moderngl.LINEAR)
            t.repeat_x = t.repeat_y = False
            self.textures[t.glo] = t
            tex.set_tex_id(t.glo)
            tex.set_status(imgui.ImTextureStatus.ok)
        elif status == imgui.ImTextureStatus.want_updates:
            t = self.textures[tex.get_tex_id()]
            pixels = self._pixels(tex)
            for r in tex.updates:
                block = np.ascontiguousarray(pixels[r.y : r.y + r.h, r.x : r.x + r.w])
                t.write(block.tobytes(), viewport=(r.x, r.y, r.w, r.h))
            tex.set_status(imgui.ImTextureStatus.ok)
        elif status == imgui.ImTextureStatus.want_destroy and tex.unused_frames > 0:
            t = self.textures.pop(tex.get_tex_id(), None)
            if t is not None:
                t.release()
            tex.set_tex_id(0)
            tex.set_status(imgui.ImTextureStatus.destroyed)

    @staticmethod
    def _pixels(tex: imgui.ImTextureData) -> np.ndarray:
        return np.asarray(tex.get_pixels_array(), dtype=np.uint8).reshape(tex.height, tex.width, 4)

    # ---- drawing ------------------------------------------------------------------------
    def render(self, draw_data: imgui.ImDrawData, target: moderngl.Framebuffer | None = None) -> None:
        self.update_textures()
        w, h = draw_data.display_size
        sx, sy = draw_data.framebuffer_scale
        fb_w, fb_h = int(w * sx), int(h * sy)
        if fb_w <= 0 or fb_h <= 0:
            return
        fbo = target or self.ctx.screen
        fbo.use()
        ctx = self.ctx
        ctx.viewport = (0, 0, fb_w, fb_h)
        ctx.enable(moderngl.BLEND)
        ctx.blend_equation = moderngl.FUNC_ADD
        ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA, moderngl.ONE, moderngl.ONE_MINUS_SRC_ALPHA
        ctx.disable(moderngl.CULL_FACE | moderngl.DEPTH_TEST)
        x0, y0 = draw_data.display_pos
        proj = np.array([[2.0 / w, 0, 0, 0], [0, -2.0 / h, 0, 0], [0, 0, -1, 0],
                         [-(2 * x0 + w) / w, (2 * y0 + h) / h, 0, 1]], dtype=np.float32)
        self.program["u_projection"].write(proj.tobytes())
        self.program["u_texture"].value = 0
        for commands in draw_data.cmd_lists:
            self._upload(commands)
            for cmd in commands.cmd_buffer:
                tex = self.textures.get(cmd.tex_ref.get_tex_id())
                if tex is None or cmd.elem_count == 0:
                    continue
                cx0, cy0, cx1, cy1 = cmd.clip_rect
                cx0, cy0 = (cx0 - x0) * sx, (cy0 - y0) * sy
                cx1, cy1 = (cx1 - x0) * sx, (cy1 - y0) * sy
                if cx1 <= cx0 or cy1 <= cy0:
                    continue
                ctx.scissor = (int(cx0), int(fb_h - cy1), int(cx1 - cx0), int(cy1 - cy0))
                tex.use(0)
                self.vao.render(moderngl.TRIANGLES, vertices=cmd.elem_count, first=cmd.idx_offset,
                                base_vertex=cmd.vtx_offset) if cmd.vtx_offset else \
                    self.vao.render(moderngl.TRIANGLES, vertices=cmd.elem_count, first=cmd.idx_offset)
        ctx.scissor = None
        ctx.disable(moderngl.BLEND)

    def _upload(self, commands) -> None:
        vsize = commands.vtx_buffer.size() * imgui.VERTEX_SIZE
        isize = commands.idx_buffer.size() * imgui.INDEX_SIZE
        for buf, size, addr in ((self.vbo, vsize, commands.vtx_buffer.data_address()),
                                (self.ibo, isize, commands.idx_buffer.data_address())):
            if buf.size < size:
                buf.orphan(max(size, buf.size * 2))
            buf.write(ctypes.string_at(addr, size))

    def release(self) -> None:
        for tex in imgui.get_platform_io().textures:
            if tex.status != imgui.ImTextureStatus.destroyed and tex.get_tex_id():
                tex.set_tex_id(0)
                tex.set_status(imgui.ImTextureStatus.destroyed)
        for t in self.textures.values():
            t.release()
        self.textures.clear()
        self.vao.release()
        self.vbo.release()
        self.ibo.release()
        self.program.release()
