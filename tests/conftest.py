"""Shared fixtures: one real headless GL context per test session (llvmpipe through EGL)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from imgui_bundle import imgui

REPO = Path(__file__).resolve().parent.parent
SHARED_ASSETS = REPO.parent / "shared" / "assets"
FAILURES = Path(__file__).resolve().parent / "_failures"


def shared_asset(relative: str) -> Path:
    """A scene from ../shared/assets, or a skip with the reason when it is absent."""
    path = SHARED_ASSETS / relative
    if not path.exists():
        pytest.skip(f"../shared/assets/{relative} is not here (tests read real scenes from ../shared, never from the repo)")
    return path


@pytest.fixture(scope="session")
def gl():
    from viewer.render.gpu.context import create_headless_context

    ctx = create_headless_context()
    yield ctx
    ctx.release()


@pytest.fixture
def make_renderer(gl):
    """make_renderer(size) -> Renderer, released after the test."""
    from viewer.render.renderer import Renderer

    made = []

    def make(size=(160, 90)):
        r = Renderer(gl, size)
        made.append(r)
        return r

    yield make
    for r in made:
        r.release()


_scenes: dict[str, object] = {}


def scene(spec: str):
    """Scenes are immutable in tests, so each is loaded once per session."""
    if spec not in _scenes:
        from viewer.scene import load_scene

        _scenes[spec] = load_scene(spec)
    return _scenes[spec]


def save_failure(name: str, **images: np.ndarray) -> Path:
    """Write PNGs for a failing comparison so that a person can look at them."""
    from PIL import Image

    FAILURES.mkdir(exist_ok=True)
    for label, img in images.items():
        Image.fromarray(np.ascontiguousarray(img)).save(FAILURES / f"{name}.{label}.png")
    return FAILURES


def diff_image(a: np.ndarray, b: np.ndarray, gain: float = 16.0) -> np.ndarray:
    d = np.abs(a.astype(np.int32) - b.astype(np.int32)).max(axis=-1)
    return np.clip(d * gain, 0, 255).astype(np.uint8)


def imgui_click(center: tuple[float, float], step):
    """Move the mouse to `center`, press and release the left button, one `step()` each,
    through the same io events a window backend sends."""
    io = imgui.get_io()
    io.add_mouse_pos_event(*center)
    step()
    io.add_mouse_button_event(0, True)
    step()
    io.add_mouse_button_event(0, False)
    return step()


PANEL_SIZE = (900, 1400)


class PanelDriver:
    """The panel, headless: an ImGui context with no window, drawn by the project's ImGui renderer
    into an offscreen framebuffer on the EGL context. Runs panel frames; clicks and types through io.add_*_event like a window would."""

    def __init__(self, gl, renderer, sc):
        from viewer.app.imgui_renderer import ImGuiRenderer
        from viewer.app.panel import Panel
        from viewer.render.settings import Settings

        self.ctx = imgui.create_context()
        io = imgui.get_io()
        io.set_ini_filename("")
        io.display_size = imgui.ImVec2(*PANEL_SIZE)
        self.gl = gl
        self.gui = ImGuiRenderer(gl)
        self.fbo = gl.simple_framebuffer(PANEL_SIZE, components=4)
        self.panel = Panel()
        self.renderer = renderer
        self.scene = sc
        self.settings = Settings()
        self.actions = []
        self.frame()

    def frame(self):
        from viewer.app.panel import PanelState

        io = imgui.get_io()
        io.delta_time = 1 / 30
        imgui.new_frame()
        plan = self.renderer.plan(self.scene, self.settings)
        state = PanelState(self.settings, self.scene, plan, {"gbuffer": 3.0, "tonemap": 1.0}, "test", [4.0, 5.0],
                           error=getattr(self, "error", None), legend=getattr(self, "legend", None))
        self.actions.append(self.panel.draw(state))
        imgui.render()
        self.fbo.use()
        self.fbo.clear(0, 0, 0, 1)
        self.gui.render(imgui.get_draw_data(), self.fbo)
        return self.actions[-1]

    def click(self, key):
        return imgui_click(self.panel.center(key), self.frame)

    def type_text(self, text):
        io = imgui.get_io()
        for ch in text:
            io.add_input_character(ord(ch))
        self.frame()

    def pixels(self):
        return np.frombuffer(self.fbo.read(components=4), np.uint8).reshape(PANEL_SIZE[1], PANEL_SIZE[0], 4)

    def close(self):
        self.gui.release()
        # moderngl re-binds the framebuffer it used last when it makes the next one; park on the
        # default one first, or that re-bind of a released name is a GL_INVALID_OPERATION.
        self.gl.detect_framebuffer(0).use()
        self.fbo.release()
        imgui.destroy_context(self.ctx)
