"""Shared fixtures: one real headless GL context per test session (llvmpipe through EGL)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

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
    from viewer.render.context import create_headless_context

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


def lighting_settings():
    """Settings that isolate lighting: no AO, glow, AA or motion blur (the forward reference has
    no G-buffer for AO, and the post effects are measured on their own)."""
    from viewer.render.settings import Settings

    s = Settings()
    s.ssao.enabled = False
    s.bloom.enabled = False
    s.aa.mode = "none"
    s.motion_blur.enabled = False
    return s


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
    from imgui_bundle import imgui

    io = imgui.get_io()
    io.add_mouse_pos_event(*center)
    step()
    io.add_mouse_button_event(0, True)
    step()
    io.add_mouse_button_event(0, False)
    return step()
