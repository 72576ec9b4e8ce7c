"""The real window under Xvfb (pytest-xvfb): pyglet through moderngl-window, the panel, input,
resizing, persistence, and the one-line refusal when there is no display.

Each case runs in a fresh process (multiprocessing "spawn"), like a user's `viewer` process:
GLX cannot detect a window's context in a process that already made an EGL context current,
which the headless tests of this session do.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
from imgui_bundle import imgui
import pytest

from conftest import imgui_click

from viewer.app.settings_store import SettingsStore
from viewer.render.graph.diagnostics import gl_object_counts
from viewer.render.settings import Settings

pytestmark = pytest.mark.skipif(not os.environ.get("DISPLAY"), reason="needs an X display (pytest-xvfb starts Xvfb when it is installed)")


def _child(case_name, tmp_path, conn):
    import traceback

    apps = []

    def make(scene="demo:atrium", size=(800, 500), scripted=True, settings=None):
        from viewer.app.window import ViewerApp

        app = ViewerApp(scene, settings or Settings(), size, store=SettingsStore(tmp_path / "settings.json"), scripted=scripted)
        apps.append(app)
        return app

    try:
        globals()[case_name](make, tmp_path)
        conn.send(None)
    except BaseException:
        conn.send(traceback.format_exc())
    finally:
        for app in apps:
            app.close()


def run_isolated(case, tmp_path, timeout=240):
    import multiprocessing as mp

    spawn = mp.get_context("spawn")
    parent, child = spawn.Pipe()
    proc = spawn.Process(target=_child, args=(case.__name__, tmp_path, child))
    proc.start()
    if not parent.poll(timeout):
        proc.kill()
        pytest.fail(f"{case.__name__} did not finish in {timeout} s")
    result = parent.recv()
    proc.join(30)
    if result is not None:
        pytest.fail(f"{case.__name__} failed in its process:\n{result}", pytrace=False)


@pytest.fixture
def isolated(tmp_path, request):
    """Run the module-level case `_<test name>` in its own process."""
    return lambda: run_isolated(globals()["_" + request.node.name.split("[")[0]], tmp_path)


def click(app, key):
    """Click a panel item, scrolling the panel first (the mouse wheel over it) while the item
    lies beyond the window's top or bottom edge."""
    io = imgui.get_io()
    for _ in range(40):
        x, y = app.panel.center(key)
        if 24 < y < app.wnd.size[1] - 12:
            break
        io.add_mouse_pos_event(60.0, app.wnd.size[1] / 2.0)
        io.add_mouse_wheel_event(0.0, -1.0 if y >= app.wnd.size[1] - 12 else 1.0)
        app.step()
    imgui_click(app.panel.center(key), app.step)


def test_window_shows_scene_and_panel(isolated):
    isolated()


def _test_window_shows_scene_and_panel(make_app, tmp_path):
    app = make_app()
    app.run(frames=3)
    shot = np.asarray(__import__("PIL.Image", fromlist=["Image"]).open(app.save_screenshot(tmp_path / "w.png")).convert("RGB"))
    scene_only = app.frame.image()
    h, w = scene_only.shape[:2]
    assert shot.shape == scene_only.shape
    bg = np.round(np.array(Settings().render.background) ** (1 / 2.2) * 255)
    # The scene is rendered: not the clear colour, and the same pixels outside the panel.
    right = slice(w // 2 + 100, w)
    assert scene_only[:, right].std() > 10 and np.abs(scene_only.reshape(-1, 3) - bg).max() > 60
    assert np.abs(shot[:, right].astype(int) - scene_only[:, right].astype(int)).mean() < 1.0
    # The panel is there: its region differs from the scene-only frame.
    x0, y0, x1, y1 = (int(v) for v in app.panel.rects["view.final"])
    panel = (slice(0, 300), slice(0, 380))
    assert np.abs(shot[panel].astype(int) - scene_only[panel].astype(int)).mean() > 20
    assert app.ctx.error == "GL_NO_ERROR"
    # The panel's fps counts the frames on screen: each interval spans the previous frame's
    # render and its swap, so it is never shorter than that render.
    assert len(app.frame_intervals) == len(app.frame_ms) == 3
    assert all(i >= m for i, m in zip(app.frame_intervals[1:], app.frame_ms[:-1]))


def test_toggle_in_window_changes_rendering(isolated):
    isolated()


def _test_toggle_in_window_changes_rendering(make_app, tmp_path):
    app = make_app(size=(800, 700))
    app.step()
    app.step()
    click(app, "view.albedo")
    assert app.settings.render.view == "albedo"
    assert [s.name for s in app.frame.plan.running] == ["gbuffer", "debug_view"]
    app.toggle_overlay()
    app.step()
    assert app.frame.plan.view == "gbuffer"


def test_resize_storm_and_minimise(isolated):
    isolated()


def _test_resize_storm_and_minimise(make_app, tmp_path):
    settings = Settings()
    settings.render.refine_frames = 0  # resizing alone: no refinement frames,
    app = make_app(size=(320, 240), settings=settings)
    app.resolution.min_scale = 1.0  # and no dynamic resolution
    rng = np.random.default_rng(3)
    sizes = [(1, 1), (2, 1), (1, 3)] + [tuple(int(v) for v in rng.integers(1, 500, 2)) for _ in range(47)]
    app.step()
    for w, h in sizes[:5]:  # warm up every code path once
        app.wnd.size = (w, h)
        app.wnd.swap_buffers()
        app.step()
    before = gl_object_counts(app.ctx)
    for w, h in sizes:
        app.wnd.size = (w, h)
        app.wnd.swap_buffers()
        app.step()
        assert app.ctx.error == "GL_NO_ERROR", (w, h)
    app.on_resize(0, 0)  # minimised
    app.step()
    assert app.ctx.error == "GL_NO_ERROR"
    app.wnd.size = sizes[4]
    app.wnd.swap_buffers()
    app.on_resize(*app.wnd.size)
    app.step()
    after = gl_object_counts(app.ctx)
    assert after == before, (before, after)
    assert app.frame.size == tuple(app.wnd.buffer_size)


def test_bad_scene_from_panel_keeps_old_scene(isolated):
    isolated()


def _test_bad_scene_from_panel_keeps_old_scene(make_app, tmp_path):
    bad = tmp_path / "broken.glb"
    bad.write_bytes(b"not a glb at all")
    app = make_app(size=(800, 700))
    old = app.scene
    app.step()
    app.panel.path_text = str(bad)
    click(app, "open")
    assert app.scene is old
    assert app.error and str(bad) in app.error
    app.step()
    assert "error" in app.panel.rects
    assert app.frame is not None and app.ctx.error == "GL_NO_ERROR"
    # A good file replaces the scene.
    assert app.open_scene("demo:cornell") and app.scene.name == "demo:cornell" and app.error is None


def test_settings_persist_and_reset(isolated):
    isolated()


def _test_settings_persist_and_reset(make_app, tmp_path):
    app = make_app(size=(800, 700), scripted=False)
    app.step()
    click(app, "lighting.ambient")
    assert app.settings.lighting.ambient is False
    stored = SettingsStore(tmp_path / "settings.json").load()
    assert stored.lighting.ambient is False
    click(app, "reset")
    assert app.settings.lighting.ambient is True
    assert SettingsStore(tmp_path / "settings.json").load().lighting.ambient is True


def test_camera_follows_drag_and_panel_keeps_its_input(isolated):
    isolated()


def _test_camera_follows_drag_and_panel_keeps_its_input(make_app, tmp_path):
    app = make_app(size=(800, 600))
    app.step()
    yaw = app.controller.yaw
    app.wnd.mouse_states.left = True
    app.input.mouse_position(700, 300)
    app.step()
    app.on_mouse_drag(720, 300, 20, 0)  # over the scene: the camera turns
    assert app.controller.yaw != yaw
    yaw = app.controller.yaw
    x, y = app.panel.center("view.final")
    app.input.mouse_position(x, y)
    app.step()
    app.on_mouse_drag(x + 5, y, 5, 0)  # over the panel: ImGui takes it
    assert app.controller.yaw == yaw
    app.wnd.mouse_states.left = False


def test_scripted_screenshot_command(tmp_path):
    out = tmp_path / "shot.png"
    env = dict(os.environ, VIEWER_SETTINGS=str(tmp_path / "s.json"))
    proc = subprocess.run([sys.executable, "-m", "viewer", "view", "demo:cornell", "--frames", "2", "--size", "640x400",
                           "--screenshot", str(out)], capture_output=True, text=True, timeout=180, env=env)
    assert proc.returncode == 0, proc.stderr
    from PIL import Image

    assert Image.open(out).size == (640, 400)
    assert not (tmp_path / "s.json").exists()  # scripted runs do not overwrite the user's settings


def test_screenshot_without_frames_saves_the_first_frame_and_exits(tmp_path):
    out = tmp_path / "first.png"
    env = dict(os.environ, VIEWER_SETTINGS=str(tmp_path / "s.json"))
    proc = subprocess.run([sys.executable, "-m", "viewer", "view", "demo:cornell", "--size", "320x200",
                           "--screenshot", str(out)], capture_output=True, text=True, timeout=180, env=env)
    assert proc.returncode == 0, proc.stderr
    assert out.exists()


def test_no_display_is_one_line(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    proc = subprocess.run([sys.executable, "-m", "viewer", "view", "demo:cornell", "--frames", "1"],
                          capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "no display" in lines[0] and "viewer render" in lines[0]


def test_keys_and_file_drop(isolated):
    isolated()


def _test_keys_and_file_drop(make_app, tmp_path):
    from viewer.scene.model import Camera

    app = make_app(size=(640, 400))
    app.step()
    keys, mods = app.wnd.keys, app.wnd.modifiers
    press = lambda k: (app.on_key(k, keys.ACTION_PRESS, mods), app.on_key(k, keys.ACTION_RELEASE, mods))
    press(keys.SPACE)
    assert app.playing is False
    t = app.time
    app.step()
    assert app.time == t  # paused
    press(keys.G)
    assert app.settings.render.view == "gbuffer"
    press(keys.G)
    assert app.settings.render.view == "final"
    app.controller.distance *= 10
    press(keys.F)
    assert app.controller.distance < Camera.framing(app.scene.bounds()).far
    press(keys.C)
    assert app.controller.mode == "fly"
    eye = app.controller.eye.copy()
    app.on_key(keys.W, keys.ACTION_PRESS, mods)
    app.step()
    app.on_key(keys.W, keys.ACTION_RELEASE, mods)
    assert np.linalg.norm(app.controller.eye - eye) > 0
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        press(keys.F12)
    finally:
        os.chdir(cwd)
    assert list(tmp_path.glob("screenshot-*.png"))
    app.on_files_dropped(0, 0, ["demo:spheres"])
    assert app.scene.name == "demo:spheres"
    press(keys.ESCAPE)
    assert app.wnd.is_closing


def test_orbit_log_and_refinement(tmp_path):
    """--orbit-seconds turns the camera, --log records each frame: while it turns the render
    scale follows the frame time (below full size on software GL), and once it stops the picture
    is full size and then refined (nothing more is rendered: the log's last frames are still)."""
    import json

    log = tmp_path / "log.json"
    env = dict(os.environ, VIEWER_SETTINGS=str(tmp_path / "s.json"))
    proc = subprocess.run([sys.executable, "-m", "viewer", "view", "demo:cornell", "--frames", "300", "--size", "640x360",
                           "--orbit-seconds", "1", "--log", str(log)], capture_output=True, text=True, timeout=240, env=env)
    assert proc.returncode == 0, proc.stderr
    frames = json.loads(log.read_text())["frames"]
    assert len(frames) == 300 and all(set(f) == {"t", "frame_ms", "scale", "moving", "full_quality"} for f in frames)
    moving = [f for f in frames if f["moving"]]
    assert moving and all(f["t"] < 1.0 + 1.0 for f in moving)  # it turned only while asked to
    still = [f for f in frames if not f["moving"]]
    assert still and all(f["scale"] == 1.0 and f["full_quality"] for f in still)
    assert [f["moving"] for f in frames] == [True] * len(moving) + [False] * len(still)  # turned, then stopped


def test_file_cameras_in_the_window(isolated):
    isolated()


def _test_file_cameras_in_the_window(make_app, tmp_path):
    """A file with cameras opens on the free camera framing the scene; the panel's camera list
    switches to the first and the second (orthographic); a drag leaves for the free camera where
    the view was."""
    import json

    from viewer.scene import gltf_builder

    tree = gltf_builder.camera_scene({"type": "perspective", "perspective": {"yfov": 0.8, "znear": 0.1}})
    tree["cameras"].append({"type": "orthographic", "orthographic": {"xmag": 2.0, "ymag": 1.5, "znear": 0.05, "zfar": 30.0}})
    tree["nodes"].append({"camera": 1, "translation": [0.0, 1.0, 6.0]})
    tree["scenes"][0]["nodes"].append(len(tree["nodes"]) - 1)
    path = tmp_path / "cameras.gltf"
    path.write_text(json.dumps(tree))
    app = make_app(str(path), size=(800, 600))
    app.step()
    assert app.file_camera is None
    from viewer.app.panel import PanelActions

    app.apply(PanelActions(file_camera=0))
    app.step()
    assert app.file_camera == 0
    assert np.allclose(app.current_camera().position, [2.5, 2.4, 4.3])
    assert not app.frame.camera.orthographic

    app.apply(PanelActions(file_camera=1))  # what picking camera 1 in the panel's list does
    app.step()
    assert app.file_camera == 1 and app.frame.camera.orthographic
    app.wnd.mouse_states.left = True
    app.input.mouse_position(700, 300)
    app.step()
    app.on_mouse_drag(720, 300, 20, 0)
    app.wnd.mouse_states.left = False
    assert app.file_camera is None, "a drag leaves the file camera for the free one"
    assert np.allclose(app.controller.target, app.scene.file_camera(1, 0.0, 800 / 600).target, atol=1e-6)
    app.step()
    assert not app.frame.camera.orthographic


def test_the_scene_is_framed_beside_the_panel_and_h_hides_it(isolated):
    isolated()


def _test_the_scene_is_framed_beside_the_panel_and_h_hides_it(make_app, tmp_path):
    """Issue 17, item 13: the free camera is centred (a lens shift) and framed (F) in the part of
    the window the panel leaves free; H hides the panel, and the view is centred in the window."""
    import PIL.Image

    app = make_app(size=(800, 500))
    app.resolution.min_scale = 1.0  # the screenshot is compared with the frame: full size
    app.step()
    app.step()
    share = app._panel_share()
    assert 0.3 < share < 0.5, share  # a 300-px panel on an 800-px window
    keys, mods = app.wnd.keys, app.wnd.modifiers
    app.on_key(keys.F, keys.ACTION_PRESS, mods)
    app.step()
    lo, hi = app.scene.bounds()
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])

    def ndc(points):
        fc = app.frame.camera
        c = (fc.view_proj_rel @ np.c_[points - fc.position, np.ones(len(points))].T).T
        return c[:, :2] / c[:, 3:]

    centre = ndc(((lo + hi) / 2)[None])[0]
    assert abs(centre[0] - share) < 0.02 and abs(centre[1]) < 0.02, (centre, share)  # the free part's centre
    x = ndc(corners)[:, 0]
    assert x.min() >= 2 * share - 1 - 1e-6 and x.max() <= 1 + 1e-6, (x, share)  # all of it beside the panel
    assert x.min() < 2 * share - 1 + 0.4  # and framed to it, not to a smaller part
    app.on_key(keys.H, keys.ACTION_PRESS, mods)
    app.on_key(keys.H, keys.ACTION_RELEASE, mods)
    app.step()
    assert not app.show_panel and app._panel_share() == 0.0
    assert abs(ndc(((lo + hi) / 2)[None])[0][0]) < 0.02  # centred in the whole window now
    shot = np.asarray(PIL.Image.open(app.save_screenshot(tmp_path / "hidden.png")).convert("RGB")).astype(int)
    diff = np.abs(shot[:, :300] - app.frame.image()[:, :300].astype(int)).mean()
    assert diff < 1.0, diff  # no panel drawn
