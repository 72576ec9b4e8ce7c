"""The interactive viewer: a moderngl-window window, input, the ImGui panel.

The app is thin. It turns input into a camera (viewer.app.camera_control) and settings (the
panel), calls the same `Renderer` that the CLI and the tests call, copies the frame's output to
the window and draws the panel over it. No rendering logic lives here.

Interactive on software GL: while the view moves, the scene is rendered at the scale the
dynamic-resolution controller picks (viewer.app.dynamic_resolution) and upsampled to the window;
when it stops, the next frame is full size and still-frame refinement averages jittered frames
into a supersampled image, after which nothing is rendered until something changes.
"""

from __future__ import annotations

import os
import sys
import time as _time
from datetime import datetime
from pathlib import Path

import numpy as np

from viewer.errors import SceneError, ViewerError, warning_lines
from viewer.render.graph.views import views_needing
from viewer.app.dynamic_resolution import left_out_while_moving
from viewer.render.renderer import Renderer, refine_limit
from viewer.render.settings import Settings
from viewer.scene import load_scene

FLY_KEYS = "wasdqe"
FIXED_DT = 1.0 / 60.0  # scripted runs (--frames) advance time by this per frame


ORBIT_DEG_PER_S = 45.0  # --orbit-seconds: the scripted orbit's speed


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def create_window(size: tuple[int, int], backend: str = "pyglet"):
    """A resizable, HiDPI-aware GL 4.3 core window, or one-line ViewerError."""
    import moderngl_window

    if not has_display():
        raise ViewerError("no display to open a window on (DISPLAY is not set); "
                          "render headless instead: viewer render [SCENE] -o out.png")
    if backend == "glfw":
        try:
            import glfw  # noqa: F401  (moderngl-window imports it; say what to install if it is not there)
        except ImportError:
            raise ViewerError("--window glfw needs the glfw package: pip install 'deferred-viewer[glfw]' "
                              "(or use the default, --window pyglet)") from None
    try:
        cls = moderngl_window.get_local_window_cls(backend)
        wnd = cls(title="Deferred viewer", size=size, resizable=True, gl_version=(4, 3), vsync=False,
                  samples=0, cursor=True, visible=True)
        moderngl_window.activate_context(window=wnd)
    except ViewerError:
        raise
    except Exception as exc:  # pyglet/glfw raise their own kinds when no display or GL is usable
        text = " ".join(str(exc).split())[:160] or exc.__class__.__name__
        raise ViewerError(f"cannot open a window ({text}); render headless instead: viewer render [SCENE] -o out.png") from None
    return wnd


class ViewerApp:
    def __init__(self, scene_spec: str, settings: Settings, size=(1280, 800), backend: str = "pyglet",
                 store=None, scripted: bool = False, orbit_seconds: float = 0.0, camera: int | None = None,
                 variant: str | None = None):
        from imgui_bundle import imgui

        from viewer.app.camera_control import CameraController
        from viewer.app.imgui_input import ImGuiInput
        from viewer.app.imgui_renderer import ImGuiRenderer
        from viewer.app.panel import Panel

        self.scene = load_scene(scene_spec)  # a bad scene at start is a one-line error, before any window
        self._warn(self.scene)
        if camera is not None and not 0 <= camera < len(self.scene.cameras):  # before any window opens
            raise ViewerError(f"--camera {camera}: {self.scene.name} has {len(self.scene.cameras)} cameras")
        if variant is not None:
            self.scene.select_variant(variant)
        self.settings = settings
        self.store = store
        self.scripted = scripted
        self.wnd = create_window(size, backend)
        self.ctx = self.wnd.ctx
        self.imgui_ctx = imgui.create_context()
        imgui.get_io().set_ini_filename("")  # window layout is not persisted; settings are
        self.gui = ImGuiRenderer(self.ctx)
        self.input = ImGuiInput(self.wnd.keys)
        self.panel = Panel()
        self.fb_size = tuple(self.wnd.buffer_size)
        self.renderer = Renderer(self.ctx, self._render_size())
        self.show_panel = True  # H hides it
        self.controller = CameraController.from_camera(self.scene.default_camera(self._free_aspect()), self.scene.bounds())
        # The file's camera that the view follows (None: the free orbit/fly camera, framing the
        # scene, where every file opens; `--camera N` or the panel's list picks a file's camera).
        # Moving the view leaves it for the free camera.
        self.file_camera: int | None = camera
        self.time = 0.0
        self.playing = True
        self.error: str | None = None
        self.frame = None
        self.frame_ms: list[float] = []  # render time of each rendered frame
        self.frame_intervals: list[float] = []  # time between rendered frames on screen: what fps counts
        self._held: set[str] = set()
        from viewer.app.reference_worker import ReferenceWorker

        self.reference = ReferenceWorker()
        self._last = _time.perf_counter()
        self._previous_view = "final"
        from viewer.app.dynamic_resolution import DynamicResolution

        self.resolution = DynamicResolution()
        self.orbit_seconds = float(orbit_seconds)
        self._started = _time.perf_counter()
        self._last_view_key = None
        self.moving = False
        self.log: list[dict] = []  # one entry per frame: what --log writes
        self._connect()

    # ---- wiring -------------------------------------------------------------------------
    def _connect(self) -> None:
        w = self.wnd
        w.resize_func = self.on_resize
        w.key_event_func = self.on_key
        w.mouse_position_event_func = self.on_mouse_move
        w.mouse_drag_event_func = self.on_mouse_drag
        w.mouse_press_event_func = lambda x, y, b: self.on_mouse_button(x, y, b, True)
        w.mouse_release_event_func = lambda x, y, b: self.on_mouse_button(x, y, b, False)
        w.mouse_scroll_event_func = self.on_scroll
        w.unicode_char_entered_func = self.input.char
        w.files_dropped_event_func = self.on_files_dropped
        w.iconify_func = lambda iconified: None

    def _render_size(self) -> tuple[int, int]:
        w, h = self.fb_size
        return max(int(w), 1), max(int(h), 1)

    @staticmethod
    def _warn(scene) -> None:
        for line in warning_lines(scene.name, scene.warnings):
            print(line, file=sys.stderr)

    # ---- events -------------------------------------------------------------------------
    def on_resize(self, width: int, height: int) -> None:
        self.fb_size = tuple(self.wnd.buffer_size) if width > 0 and height > 0 else (0, 0)

    def on_mouse_move(self, x, y, dx, dy) -> None:
        self.input.mouse_position(x, y)

    def on_mouse_button(self, x, y, button, down: bool) -> None:
        self.input.mouse_position(x, y)
        self.input.mouse_button(button, down)

    def on_mouse_drag(self, x, y, dx, dy) -> None:
        self.input.mouse_position(x, y)
        if self.input.wants_mouse:
            return
        states = self.wnd.mouse_states
        shift = self.wnd.modifiers.shift
        if self.controller.mode == "orbit" and (states.middle or (states.left and shift)):
            self._free().pan(dx, dy, self.wnd.size[1])
        elif states.left or states.right:
            self._free().rotate(dx, dy)

    def on_scroll(self, dx, dy) -> None:
        self.input.scroll(dx, dy)
        if not self.input.wants_mouse:
            self._free().zoom(dy)

    def on_key(self, key, action, modifiers) -> None:
        keys = self.wnd.keys
        down = action == keys.ACTION_PRESS
        self.input.key(key, down, modifiers)
        if self.input.wants_keyboard:
            return
        letter = next((c for c in FLY_KEYS if key == getattr(keys, c.upper())), None)
        if letter:
            (self._held.add if down else self._held.discard)(letter)
        if not down:
            return
        if key == keys.ESCAPE:
            self.wnd.close()
        elif key == keys.SPACE:
            self.playing = not self.playing
        elif key == keys.F:
            self._free().frame_scene(self._free_aspect())
        elif key == keys.H:
            self.show_panel = not self.show_panel
        elif key == keys.F12:
            self.save_screenshot()
        elif key == keys.G:
            self.toggle_overlay()
        elif key == keys.C:
            self.controller.mode = "fly" if self.controller.mode == "orbit" else "orbit"

    def on_files_dropped(self, x, y, paths) -> None:
        if paths:
            self.open_scene(str(paths[0]))

    # ---- actions ------------------------------------------------------------------------
    def toggle_overlay(self) -> None:
        view = self.settings.render.view
        if view == "gbuffer":
            self.settings.render.view = self._previous_view if self._previous_view != "gbuffer" else "final"
        else:
            self._previous_view = view
            self.settings.render.view = "gbuffer"

    def open_scene(self, spec: str) -> bool:
        """Load another scene; on failure keep the current one and show the error in the panel."""
        from viewer.app.camera_control import CameraController

        try:
            scene = load_scene(spec)
        except SceneError as exc:
            self.error = str(exc)
            return False
        self._warn(scene)
        self.scene = scene
        self.error = None
        self.time = 0.0
        self.controller = CameraController.from_camera(scene.default_camera(self._free_aspect()), scene.bounds())
        self.file_camera = None
        return True

    # ---- the camera ---------------------------------------------------------------------
    def current_camera(self):
        """The file camera being followed (where its node is now, as its author framed it), else
        the free camera, centred in the part of the window the panel leaves free (a lens shift)."""
        from dataclasses import replace

        if self.file_camera is not None:  # its shot kept whole in the part the panel leaves free
            cam = self.scene.file_camera(self.file_camera, self.time, self._free_aspect() or None)
            return replace(cam, shift=(self._panel_share(), 0.0))
        return replace(self.controller.camera(), shift=(self._panel_share(), 0.0))

    @staticmethod
    def _label_tiles(legend, scale) -> None:
        """The G-buffer overlay's tile names, on top of the picture (window pixels)."""
        if legend is None or not legend.tiles:
            return
        from imgui_bundle import imgui

        draw = imgui.get_background_draw_list()  # above the scene, below the panel
        for name, (x, y, _, _) in legend.tiles:
            pos = imgui.ImVec2(x * scale[0] + 4, y * scale[1] + 2)
            size = imgui.calc_text_size(name)
            draw.add_rect_filled(imgui.ImVec2(pos.x - 2, pos.y - 1), imgui.ImVec2(pos.x + size.x + 2, pos.y + size.y + 1),
                                 imgui.get_color_u32(imgui.ImVec4(0.0, 0.0, 0.0, 0.75)))
            draw.add_text(pos, imgui.get_color_u32(imgui.ImVec4(1.0, 1.0, 1.0, 1.0)), name)

    def _panel_share(self) -> float:
        """The share of the window's width, from the left, that the open panel covers (0 when it
        is hidden or collapsed, or would leave less than 40 % of the window)."""
        left, right, expanded = self.panel.covers
        win_w = max(self.wnd.size[0], 1)
        docked = left < 40.0  # a panel dragged away from the left edge leaves no strip to centre on
        share = right / win_w if (self.show_panel and expanded and docked) else 0.0
        return share if 0.0 < share <= 0.6 else 0.0

    def _free_aspect(self) -> float:
        """Width / height of the part of the window the panel leaves free: what framing fits."""
        w, h = self.fb_size
        return w * (1.0 - self._panel_share()) / max(h, 1)

    def _free(self):
        """The free camera's controller, taking over from a file camera where the view is now."""
        from viewer.app.camera_control import CameraController

        if self.file_camera is not None:
            cam = self.scene.file_camera(self.file_camera, self.time, self._free_aspect() or None)
            mode = self.controller.mode
            self.controller = CameraController.from_camera(cam, self.scene.bounds())
            self.controller.mode = mode
            self.file_camera = None
        return self.controller

    def save_screenshot(self, path: str | Path | None = None) -> Path:
        """The window's framebuffer, panel included, as a PNG."""
        from PIL import Image

        path = Path(path or f"screenshot-{datetime.now():%Y%m%d-%H%M%S}.png")
        w, h = self.wnd.buffer_size
        # Reading the default framebuffer directly sets GL_INVALID_OPERATION on Mesa (moderngl
        # selects a colour attachment as read buffer); blit it to an offscreen target first.
        tmp = self.ctx.simple_framebuffer((w, h), components=4)
        try:
            self.ctx.copy_framebuffer(tmp, self.wnd.fbo)
            data = tmp.read(components=3, alignment=1)
        finally:
            tmp.release()
        Image.fromarray(np.frombuffer(data, np.uint8).reshape(h, w, 3)[::-1]).save(path)
        print(f"screenshot: {path}")
        return path

    def apply(self, actions) -> None:
        if actions.open_path:
            self.open_scene(actions.open_path)
        if actions.light_count is not None:
            from viewer.scene.demos import set_light_count

            set_light_count(self.scene, actions.light_count)
        if actions.reset_settings:
            self.settings = Settings()
        if actions.frame_scene:
            self._free().frame_scene(self._free_aspect())
        if actions.camera_mode:
            self.controller.mode = actions.camera_mode
        if actions.file_camera is not None:
            if actions.file_camera < 0:
                self._free()
            else:
                self.file_camera = actions.file_camera
            self.renderer.reset_history()  # a cut: temporal AA's history shows another view
        if actions.variant is not None:  # the renderer re-plans what the new materials change
            self.scene.select_variant(actions.variant if actions.variant >= 0 else None)
        if actions.time is not None:
            self.time = actions.time
        if actions.toggle_play:
            self.playing = not self.playing
        if actions.screenshot:
            self._want_screenshot = True

    # ---- the frame ----------------------------------------------------------------------
    def _view_key(self, camera) -> tuple:
        """What the picture depends on: camera, time, settings, scene, window size."""
        return (repr(camera), self.time, repr(self.settings.to_dict()), id(self.scene), self.scene.variant, self.fb_size,
                self.settings.render.view)

    def step(self) -> None:
        """One frame: input state -> panel -> render -> panel on top. (Events are pumped by swap.)"""
        from imgui_bundle import imgui

        from viewer.app.panel import PanelState
        from viewer.render.legend import legend_for

        now = _time.perf_counter()
        interval = now - self._last
        dt = FIXED_DT if self.scripted else min(interval, 0.25)
        self._last = now
        if self.playing and self.scene.animated:
            self.time += dt * self.settings.animation.speed
        if self.controller.mode == "fly" and self._held:
            self._free().fly_step(self._held, dt)
        if now - self._started < self.orbit_seconds:  # --orbit-seconds: turn at 45 deg/s of wall time
            self._free().yaw += np.radians(ORBIT_DEG_PER_S) * min(interval, 0.25)

        win_w, win_h = self.wnd.size
        fb_w, fb_h = self.fb_size
        if min(fb_w, fb_h, win_w, win_h) <= 0:  # minimised: nothing to draw
            return
        io = imgui.get_io()
        io.display_size = imgui.ImVec2(win_w, win_h)
        io.display_framebuffer_scale = imgui.ImVec2(fb_w / win_w, fb_h / win_h)
        io.delta_time = max(dt, 1e-4)
        self._want_screenshot = False
        imgui.new_frame()
        r = self.renderer
        state = PanelState(self.settings, self.scene, self.frame.plan if self.frame else r.plan(self.scene, self.settings),
                           self.frame.timings if self.frame else {}, r.timer.label, self.frame_ms, self.controller.mode,
                           self.time, self.playing, self.error,
                           1000.0 / np.median(self.frame_intervals[-30:]) if self.frame_intervals else 0.0,
                           self.reference.status if self.settings.render.view in views_needing("ao_reference") else "",
                           scale=self.resolution.scale, refined=self.frame.refined if self.frame else 0,
                           refine_total=refine_limit(self.settings),
                           left_out=left_out_while_moving(self.settings, self.resolution.scale) if self.moving else (),
                           file_camera=self.file_camera, legend=legend_for(self.frame) if self.frame else None)
        if self.show_panel:
            self.apply(self.panel.draw(state))
        self._label_tiles(state.legend, (win_w / fb_w, win_h / fb_h))
        imgui.render()

        from viewer.app.dynamic_resolution import settings_at_scale
        from viewer.render.lighting.ao_params import ssao_radius

        camera = self.current_camera()
        key = self._view_key(camera)
        self.moving = key != self._last_view_key
        self._last_view_key = key
        scale = self.resolution.update(interval * 1e3, self.moving)
        refined_enough = (self.frame is not None and not self.moving
                          and self.frame.refined >= max(refine_limit(self.settings), 1))
        if not refined_enough:  # a still, fully refined picture needs no new frame
            r.resize((fb_w, fb_h), self.resolution.render_size((fb_w, fb_h)))
            inputs = self.reference.inputs(self.settings.render.view, self.scene, camera, (fb_w, fb_h),
                                           ssao_radius(self.scene, self.settings))
            t0 = _time.perf_counter()
            self.frame = r.render(self.scene, camera, settings_at_scale(self.settings, scale), self.time, inputs=inputs,
                                  refine=not self.moving, present_into=self.wnd.fbo)
            self.frame_ms.append((_time.perf_counter() - t0) * 1e3)
            del self.frame_ms[:-240]
            self.frame_intervals.append(interval * 1e3)  # the render plus the panel and the swap
            del self.frame_intervals[:-240]
        if not (self.frame.presented and not refined_enough):  # else the present pass drew into the window
            self.ctx.copy_framebuffer(self.wnd.fbo, r.pool.framebuffer((self.frame.plan.output,)))
        self.gui.render(imgui.get_draw_data(), self.wnd.fbo)
        # t: when this frame's picture is on screen; frame_ms: the interval since the previous frame
        self.log.append({"t": _time.perf_counter() - self._started, "frame_ms": interval * 1e3, "scale": scale,
                         "moving": self.moving, "full_quality": (not self.moving) and self.frame.size == (fb_w, fb_h)})
        if self._want_screenshot:
            self.save_screenshot()
        if self.store is not None and not self.scripted:
            self.store.save(self.settings)

    def run(self, frames: int | None = None, screenshot: str | None = None, log: str | None = None) -> None:
        n = 0
        try:
            while not self.wnd.is_closing:
                self.step()
                n += 1
                if frames is not None and n >= frames:
                    if screenshot:
                        self.save_screenshot(screenshot)
                    break
                self.wnd.swap_buffers()
        finally:
            if log:
                import json

                Path(log).write_text(json.dumps({"frames": self.log}, indent=1) + "\n")
            if self.store is not None and not self.scripted:
                self.store.save(self.settings)

    def close(self) -> None:
        from imgui_bundle import imgui

        self.renderer.release()
        self.gui.release()
        imgui.destroy_context(self.imgui_ctx)
        self.wnd.destroy()
