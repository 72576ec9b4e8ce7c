"""The panel, headless: an ImGui context with no window, driven by synthetic input events and
drawn by the project's ImGui renderer into an offscreen framebuffer on the EGL context."""

from __future__ import annotations

import pytest
from imgui_bundle import imgui

from conftest import PANEL_SIZE, PanelDriver, imgui_click, scene
from viewer.render.graph.framegraph import DISABLED
from viewer.render.graph.views import view_names


@pytest.fixture
def driver(gl, make_renderer):
    d = PanelDriver(gl, make_renderer((64, 64)), scene("demo:cornell"))
    d.frame()
    yield d
    d.close()


def test_panel_draws_with_the_new_texture_api(driver):
    """The font atlas went through want_create -> ok, and the panel's pixels are there."""
    textures = list(imgui.get_platform_io().textures)
    assert textures and all(t.status == imgui.ImTextureStatus.ok for t in textures)
    assert all(t.get_tex_id() in driver.gui.textures for t in textures)
    px = driver.pixels()
    panel_region = px[:, :400, :3]
    assert panel_region.std() > 10  # text and widgets, not a flat colour
    assert driver.gl.error == "GL_NO_ERROR"


def test_toggling_a_setting_changes_settings_and_plan(driver):
    assert driver.renderer.plan(driver.scene, driver.settings).step("light_volumes").runs
    driver.click("lighting.punctual")
    assert driver.settings.lighting.punctual is False
    assert any(a.settings_changed for a in driver.actions[-3:])
    step = driver.renderer.plan(driver.scene, driver.settings).step("light_volumes")
    assert not step.runs and step.reason == DISABLED
    driver.click("lighting.punctual")
    assert driver.settings.lighting.punctual is True


def test_view_selector_reaches_every_view(driver):
    for view in view_names():
        driver.click(f"view.{view}")
        assert driver.settings.render.view == view
        assert driver.renderer.plan(driver.scene, driver.settings).view == view


def test_panel_takes_the_mouse_over_itself(driver):
    io = imgui.get_io()
    x, y = driver.panel.center("lighting.punctual")
    io.add_mouse_pos_event(x, y)
    driver.frame()
    assert io.want_capture_mouse
    io.add_mouse_pos_event(PANEL_SIZE[0] - 5, PANEL_SIZE[1] - 5)
    driver.frame()
    driver.frame()
    assert not io.want_capture_mouse


def test_open_field_and_button(driver):
    driver.click("path")
    driver.type_text("/no/such/scene.glb")
    driver.click("open")
    asked = [a.open_path for a in driver.actions[-3:] if a.open_path]
    assert asked == ["/no/such/scene.glb"]
    # The app would show the error; the panel draws it in its own rectangle.
    driver.error = "viewer: /no/such/scene.glb: no such file"
    driver.frame()
    assert "error" in driver.panel.rects


def test_reset_button(driver):
    driver.click("reset")
    assert any(a.reset_settings for a in driver.actions[-3:])


def test_light_count_slider(gl, make_renderer):
    from viewer.scene import load_scene

    d = PanelDriver(gl, make_renderer((64, 64)), load_scene("demo:spheres?lights=16"))
    try:
        d.frame()
        from viewer.app.panel import ITEM_WIDTH

        x0, y0, x1, y1 = d.panel.rects["light_count"]  # the rectangle includes the label on the right
        imgui_click((x0 + 0.75 * ITEM_WIDTH, (y0 + y1) / 2), d.frame)
        d.frame()
        asked = [a.light_count for a in d.actions if a.light_count is not None]
        assert asked and asked[-1] > 16
        from viewer.scene.demos import set_light_count

        set_light_count(d.scene, asked[-1])
        assert len(d.scene.light_rig) == asked[-1] and d.scene.name == f"demo:spheres?lights={asked[-1]}"
        assert d.renderer.plan(d.scene, d.settings).step("light_volumes").runs
        set_light_count(d.scene, 0)
        assert d.renderer.plan(d.scene, d.settings).step("light_volumes").reason == "not needed"
    finally:
        d.close()


def test_every_settings_group_has_a_readable_title():
    """Issue 17, item 14: not "Ssao", "Aa", "Motion_blur"."""
    from viewer.app.panel import group_title
    from viewer.render.settings import Settings, walk

    groups = {leaf.key.split(".")[0] for leaf in walk(Settings())}
    titles = {g: group_title(g) for g in groups}
    assert titles["ssao"].startswith("Ambient occlusion") and titles["aa"] == "Antialiasing"
    assert titles["motion_blur"] == "Motion blur" and titles["gbuffer"] == "G-buffer"
    assert all("_" not in t and t[0].isupper() for t in titles.values()), titles
