"""The ImGui panel: scene info, the view selector, every setting, live pass timings, the frame plan.

The settings section is generated from the settings tree (`viewer.render.settings.walk`): a new
setting shows up here with the right widget (checkbox, combo, slider, colour) and its help as a
tooltip, without touching this file. The panel only reads state and returns what the user asked
for (`PanelActions`); the app applies it. Every widget's rectangle is recorded in `rects`, keyed
by setting or action name, so that tests can click it with synthetic mouse events.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from imgui_bundle import imgui

from viewer.errors import SettingsError
from viewer.render.settings import Settings, set_value, walk
from viewer.render.graph.views import view_names

PANEL_WIDTH = 300  # a quarter of a 1280-px window; the scene is framed in the rest (window.py)
VIEW_COLUMNS = 2
ITEM_WIDTH = 140
ERROR_COLOR = imgui.ImVec4(1.0, 0.35, 0.3, 1.0)
DIM_COLOR = imgui.ImVec4(0.65, 0.65, 0.65, 1.0)
OPEN_GROUPS = ("render", "lighting")
# Section titles of the settings groups; a new group without one is shown as its name, spaced.
GROUP_TITLES = {"aa": "Antialiasing", "ssao": "Ambient occlusion (SSAO)", "motion_blur": "Motion blur",
                "gbuffer": "G-buffer", "plan": "Frame plan settings", "profile": "Profiling", "debug": "Debug views"}


def group_title(group: str) -> str:
    return GROUP_TITLES.get(group, group.replace("_", " ").capitalize())


@dataclass
class PanelState:
    """What the panel shows (read-only for the panel)."""

    settings: Settings
    scene: object
    plan: object = None
    timings: dict = field(default_factory=dict)
    timing_label: str = ""
    frame_ms_history: list = field(default_factory=list)
    camera_mode: str = "orbit"
    time: float = 0.0
    playing: bool = True
    error: str | None = None
    fps: float = 0.0
    note: str = ""  # e.g. that the reference AO is being computed
    scale: float = 1.0  # dynamic resolution: the render size per axis, of the window's
    refined: int = 0  # still-frame refinement: jittered frames in the picture
    refine_total: int = 0  # the frames a still picture takes (render.refine_frames)
    left_out: tuple = ()  # effects the moving frame leaves out (render.moving_effects = reduced)
    file_camera: int | None = None  # the file's camera the view follows (None: the free camera)
    legend: object = None  # viewer.render.legend.Legend of the view on screen (None: the final image)


def status_refining(done: int, total: int) -> str:
    return f"refining {done} / {total}" if done < total else f"refined: {total} frames"


def status_moving(left_out: tuple) -> str:
    return "moving: " + ", ".join(g.replace("_", " ") for g in left_out) + " off"


@dataclass
class PanelActions:
    """What the user asked for this frame."""

    open_path: str | None = None
    reset_settings: bool = False
    frame_scene: bool = False
    screenshot: bool = False
    camera_mode: str | None = None
    time: float | None = None
    toggle_play: bool = False
    settings_changed: bool = False
    light_count: int | None = None
    file_camera: int | None = None  # follow the file's camera N; -1: the free camera
    variant: int | None = None  # draw the file's material variant N; -1: its own materials


class Panel:
    def __init__(self):
        self.rects: dict[str, tuple[float, float, float, float]] = {}
        self.path_text = ""
        self.settings_error: str | None = None
        self.covers = (8.0, 8.0 + PANEL_WIDTH, True)  # (left and right edge in window pixels, open), as last drawn
        self._light_count: int | None = None
        self._light_count_active = False
        # Controls that are state, not settings, shown inside a settings group's header.
        self._extras = {"animation": self._animation_controls}

    def _record(self, key: str) -> None:
        lo, hi = imgui.get_item_rect_min(), imgui.get_item_rect_max()
        self.rects[key] = (lo.x, lo.y, hi.x, hi.y)

    def center(self, key: str) -> tuple[float, float]:
        x0, y0, x1, y1 = self.rects[key]
        return (x0 + x1) / 2.0, (y0 + y1) / 2.0

    # ---- the whole panel --------------------------------------------------------------------
    def draw(self, state: PanelState) -> PanelActions:
        actions = PanelActions()
        imgui.set_next_window_pos(imgui.ImVec2(8, 8), imgui.Cond_.first_use_ever)
        height = max(imgui.get_io().display_size.y - 16, 100)
        imgui.set_next_window_size(imgui.ImVec2(PANEL_WIDTH, height), imgui.Cond_.first_use_ever)
        expanded, _ = imgui.begin("Deferred viewer (H hides)")
        x = imgui.get_window_pos().x
        self.covers = (x, x + imgui.get_window_width(), expanded)
        if not expanded:  # collapsed to its title bar
            imgui.end()
            return actions
        imgui.push_item_width(ITEM_WIDTH)
        self._status_line(state)
        if imgui.button("Reset settings"):
            actions.reset_settings = True
        self._record("reset")
        imgui.same_line()
        if imgui.button("Screenshot (F12)"):
            actions.screenshot = True
        self._record("screenshot")
        self._scene_section(state, actions)
        self._view_section(state, actions)
        self._settings_section(state, actions)
        self._timing_section(state)
        self._plan_section(state)
        imgui.pop_item_width()
        imgui.end()
        return actions

    # ---- sections ---------------------------------------------------------------------------
    def _status_line(self, state: PanelState) -> None:
        """What a user looks for first, above the fold: the frame rate, the frame time, and the
        render scale of dynamic resolution (and refinement when the view stands still)."""
        last = state.frame_ms_history[-1] if state.frame_ms_history else 0.0
        imgui.text(f"{state.fps:.1f} fps  {last:.0f} ms  scale {state.scale:.2f}")
        if imgui.is_item_hovered():
            imgui.set_tooltip("frames per second, the last frame's time, the render scale per axis (dynamic "
                              "resolution)")
        self._record("scale")
        # One line always, so that the widgets below keep their place from frame to frame: still,
        # the frames averaged so far of those the picture takes; moving, what the frame leaves out.
        if state.refined:
            imgui.text(status_refining(state.refined, state.refine_total))
        elif state.left_out:
            imgui.text(status_moving(state.left_out))
            if imgui.is_item_hovered():
                imgui.set_tooltip("while the view moves below full resolution (render.moving_effects = reduced); the "
                                  "still picture brings them back")
        else:
            imgui.text(" ")
        self._record("frame_state")

    def _scene_section(self, state: PanelState, actions: PanelActions) -> None:
        sc = state.scene
        imgui.set_next_item_open(True, imgui.Cond_.first_use_ever)
        if not imgui.collapsing_header("Scene"):
            return
        imgui.push_text_wrap_pos(PANEL_WIDTH - 16)  # long names and counts wrap instead of running off the panel
        imgui.text(f"{sc.name}")
        imgui.text_colored(DIM_COLOR, f"{sc.triangle_count} triangles, {len(sc.meshes)} meshes, {len(sc.materials)} materials")
        kinds = {t: sum(1 for l in sc.lights if l.type == t) for t in ("point", "spot", "directional")}
        imgui.text_colored(DIM_COLOR, "lights: " + ", ".join(f"{n} {t}" for t, n in kinds.items() if n) if sc.lights else "no lights")
        lo, hi = sc.bounds()
        imgui.text_colored(DIM_COLOR, f"size {hi[0] - lo[0]:.3g} x {hi[1] - lo[1]:.3g} x {hi[2] - lo[2]:.3g}")
        imgui.pop_text_wrap_pos()
        from viewer.scene.demos import takes_light_count

        if takes_light_count(sc):
            current = len(sc.light_rig) if sc.light_rig is not None else 0
            if self._light_count is None or not self._light_count_active:
                self._light_count = current
            _, self._light_count = imgui.slider_int("lights (animated)", self._light_count, 0, 4096, "%d",
                                                    imgui.SliderFlags_.logarithmic)
            self._light_count_active = imgui.is_item_active()
            self._record("light_count")
            # Rebuild the rig once the slider is let go, not on every step of a drag.
            if not self._light_count_active and self._light_count != current:
                actions.light_count = int(self._light_count)
        _, self.path_text = imgui.input_text("##path", self.path_text)
        self._record("path")
        imgui.same_line()
        if imgui.button("Open") and self.path_text.strip():
            actions.open_path = self.path_text.strip()
        self._record("open")
        if state.error:
            imgui.push_text_wrap_pos(PANEL_WIDTH - 16)
            imgui.text_colored(ERROR_COLOR, state.error)
            imgui.pop_text_wrap_pos()
            self._record("error")
        imgui.push_text_wrap_pos(PANEL_WIDTH - 16)
        imgui.text_colored(DIM_COLOR, "drop a .gltf/.glb/.obj on the window to open it")
        imgui.pop_text_wrap_pos()
        if imgui.radio_button("orbit", state.camera_mode == "orbit"):
            actions.camera_mode = "orbit"
        self._record("camera.orbit")
        imgui.same_line()
        if imgui.radio_button("fly (WASD)", state.camera_mode == "fly"):
            actions.camera_mode = "fly"
        self._record("camera.fly")
        imgui.same_line()
        if imgui.button("Frame (F)"):
            actions.frame_scene = True
        self._record("frame")
        cameras = getattr(state.scene, "cameras", [])
        if cameras:
            names = ["free (orbit / fly)"] + [f"{i}: {c.name} ({c.projection})" for i, c in enumerate(cameras)]
            current = 0 if state.file_camera is None else state.file_camera + 1
            changed, picked = imgui.combo("camera", current, names)
            if changed and picked != current:
                actions.file_camera = picked - 1
            self._record("file_camera")
        variants = getattr(state.scene, "variants", [])
        if variants:  # KHR_materials_variants
            names = ["the file's own materials"] + [f"{i}: {v}" for i, v in enumerate(variants)]
            current = 0 if state.scene.variant is None else state.scene.variant + 1
            changed, picked = imgui.combo("variant", current, names)
            if changed and picked != current:
                actions.variant = picked - 1
            self._record("variant")

    def _view_section(self, state: PanelState, actions: PanelActions) -> None:
        imgui.set_next_item_open(True, imgui.Cond_.first_use_ever)
        if not imgui.collapsing_header("View"):
            return
        current = state.settings.render.view
        for i, view in enumerate(view_names()):
            if i % VIEW_COLUMNS:  # two columns: the longest names ("ao_reference", the overlay) fit
                imgui.same_line(8 + (i % VIEW_COLUMNS) * (PANEL_WIDTH - 16) / VIEW_COLUMNS)
            label = "G-buffer overlay" if view == "gbuffer" else view
            if imgui.radio_button(f"{label}##view", current == view):
                self._set(state, "render.view", view, actions)
            self._record(f"view.{view}")
        if state.note:
            imgui.text_colored(DIM_COLOR, state.note)
        if state.legend is not None:
            self._legend(state.legend)

    def _legend(self, legend) -> None:
        """What the view's colours mean: its title, its colour bar with the range, why it is empty."""
        from viewer.render.legend import heat_rgb, signed_rgb

        imgui.push_text_wrap_pos(PANEL_WIDTH - 16)
        imgui.text_colored(DIM_COLOR, legend.title)
        if legend.empty:
            imgui.text_colored(ERROR_COLOR, legend.empty)
            self._record("legend.empty")
        imgui.pop_text_wrap_pos()
        if legend.scale:
            draw = imgui.get_window_draw_list()
            x0, y0 = imgui.get_cursor_screen_pos().x, imgui.get_cursor_screen_pos().y
            width, height, steps = PANEL_WIDTH - 32, 10.0, 32
            t = (np.arange(steps + 1)) / steps
            rgb = heat_rgb(t) if legend.scale == "heat" else signed_rgb(2.0 * t - 1.0)
            cols = [imgui.get_color_u32(imgui.ImVec4(*c, 1.0)) for c in rgb]
            for k in range(steps):
                a, b = x0 + width * k / steps, x0 + width * (k + 1) / steps
                draw.add_rect_filled_multi_color(imgui.ImVec2(a, y0), imgui.ImVec2(b, y0 + height), cols[k], cols[k + 1],
                                                 cols[k + 1], cols[k])
            imgui.dummy(imgui.ImVec2(width, height))
            self._record("legend.bar")
            hi = f"{legend.hi:g}{' ' + legend.unit if legend.unit else ''}{' or more' if legend.scale == 'heat' else ''}"
            imgui.text_colored(DIM_COLOR, f"{legend.lo:g}")
            imgui.same_line(width - imgui.calc_text_size(hi).x + 8)
            imgui.text_colored(DIM_COLOR, hi)

    def _settings_section(self, state: PanelState, actions: PanelActions) -> None:
        group = None
        open_group = False
        for leaf in walk(state.settings):
            g, name = leaf.key.split(".")
            if leaf.key == "render.view":
                continue
            if g != group:
                if open_group and group in self._extras:
                    self._extras[group](state, actions)
                group = g
                if g in OPEN_GROUPS:
                    imgui.set_next_item_open(True, imgui.Cond_.first_use_ever)
                open_group = imgui.collapsing_header(f"{group_title(g)}##{g}")
                self._record(f"group.{g}")
            if not open_group:
                continue
            label = f"{name}##{leaf.key}"
            changed, value = self._widget(label, leaf)
            self._record(leaf.key)
            if imgui.is_item_hovered():
                imgui.set_tooltip(f"{leaf.key}: {leaf.help}")
            if changed:
                self._set(state, leaf.key, value, actions)
        if open_group and group in self._extras:
            self._extras[group](state, actions)
        if self.settings_error:
            imgui.text_colored(ERROR_COLOR, self.settings_error)

    @staticmethod
    def _widget(label: str, leaf):
        if leaf.type is bool:
            return imgui.checkbox(label, leaf.value)
        if leaf.choices:
            changed, index = imgui.combo(label, leaf.choices.index(leaf.value), list(leaf.choices))
            return changed, leaf.choices[index]
        if leaf.type is tuple:
            changed, color = imgui.color_edit3(label, list(leaf.value), imgui.ColorEditFlags_.hdr | imgui.ColorEditFlags_.float)
            return changed, tuple(color)
        if leaf.type is int:
            return imgui.slider_int(label, leaf.value, int(leaf.min), int(leaf.max))
        if leaf.type is float:
            lo, hi = float(leaf.min), float(leaf.max)
            flags = imgui.SliderFlags_.logarithmic if (leaf.log and lo > 0) else 0
            changed, value = imgui.slider_float(label, float(leaf.value), lo, hi, "%.4g", flags)
            return changed, float(np.clip(value, leaf.min, leaf.max))
        if leaf.type is str:  # free text (an environment file): applied on Enter
            return imgui.input_text(label, leaf.value, imgui.InputTextFlags_.enter_returns_true)
        imgui.text(f"{label.split('##')[0]}: {leaf.value}")
        return False, leaf.value

    def _animation_controls(self, state: PanelState, actions: PanelActions) -> None:
        if imgui.button("Pause (Space)" if state.playing else "Play (Space)"):
            actions.toggle_play = True
        self._record("play")
        changed, t = imgui.slider_float("time (s)", float(state.time), 0.0, max(10.0, float(state.time)), "%.2f")
        self._record("time")
        if changed:
            actions.time = float(t)

    def _timing_section(self, state: PanelState) -> None:
        imgui.set_next_item_open(True, imgui.Cond_.first_use_ever)
        if not imgui.collapsing_header("Timing"):
            return
        imgui.text_colored(DIM_COLOR, state.timing_label)
        total = sum(state.timings.values())
        for name, ms in state.timings.items():
            imgui.progress_bar(ms / total if total > 0 else 0.0, imgui.ImVec2(-1, 0), f"{name}  {ms:.2f} ms")
        hist = np.asarray(state.frame_ms_history[-120:] or [0.0], dtype=np.float32)
        imgui.plot_lines("##frame_ms", hist, overlay_text=f"frame {hist[-1]:.1f} ms  ({state.fps:.1f} fps)",
                         graph_size=imgui.ImVec2(-1, 50))
        self._record("frame_plot")

    def _plan_section(self, state: PanelState) -> None:
        if state.plan is not None:
            imgui.set_next_item_open(True, imgui.Cond_.first_use_ever)
        if state.plan is None or not imgui.collapsing_header("Frame plan"):
            return
        if imgui.begin_table("plan", 4, imgui.TableFlags_.row_bg | imgui.TableFlags_.borders_inner_v):
            for column in ("pass", "runs", "reason / terms left out", "MiB"):
                imgui.table_setup_column(column)
            imgui.table_headers_row()
            for step in state.plan.steps:
                off = {t: why for t, why in step.terms.items() if why is not None}
                imgui.table_next_row()
                imgui.table_next_column()
                imgui.text(step.name)
                imgui.table_next_column()
                imgui.text("yes" if step.runs else "no")
                imgui.table_next_column()
                imgui.text_colored(DIM_COLOR, step.reason or ("no " + ", ".join(off) if off else "")
                                   or ("why?" if step.explained else ""))
                if (step.reason or off or step.explained) and imgui.is_item_hovered():
                    imgui.set_tooltip(step.detail if step.reason or step.explained and not off
                                      else "\n".join(f"{t}: {w[0]}: {w[1]}" for t, w in off.items()))
                imgui.table_next_column()
                imgui.text(f"{step.bytes / 2**20:.2f}" if step.runs else "")
            imgui.end_table()
        imgui.text_colored(DIM_COLOR, f"targets {state.plan.total_bytes / 2**20:.1f} MiB")

    def _set(self, state: PanelState, key: str, value, actions: PanelActions) -> None:
        try:
            set_value(state.settings, key, value, "panel")
            self.settings_error = None
            actions.settings_changed = True
        except SettingsError as exc:
            self.settings_error = str(exc)
