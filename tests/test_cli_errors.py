"""Bad input: one line naming the file (or the key) and the problem, exit code 2, no traceback."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from viewer.cli import main


def run_cli(capsys, *argv) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_line_error(code, err, *needles):
    assert code == 2
    lines = [l for l in err.splitlines() if l.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("viewer: error: ")
    assert "Traceback" not in err
    for n in needles:
        assert n in lines[0], (n, lines[0])


@pytest.fixture
def bad_files(tmp_path):
    files = {
        "random.glb": os.urandom(300),
        "truncated.glb": b"glTF" + (2).to_bytes(4, "little") + (5000).to_bytes(4, "little") + b"\0" * 100,
        "broken.gltf": b'{"asset": {"version": "2.0"}, "meshes": [',
        "not_gltf.gltf": b'{"hello": 1}',
        "latin1.obj": "v 0 0 0 # caf\xe9\n".encode("latin-1"),
        "bad_index.obj": b"v 0 0 0\nv 1 0 0\nf 1 2 3\n",
        "scene.fbx": b"whatever",
    }
    for name, data in files.items():
        (tmp_path / name).write_bytes(data)
    (tmp_path / "folder.glb").mkdir()
    return tmp_path


@pytest.mark.parametrize("name,needle", [
    ("random.glb", "not a GLB file"),
    ("truncated.glb", "truncated"),
    ("broken.gltf", "not valid glTF JSON"),
    ("not_gltf.gltf", "no 'asset'"),
    ("latin1.obj", "not UTF-8"),
    ("bad_index.obj", "not a readable OBJ"),
    ("scene.fbx", "unsupported file type '.fbx'"),
    ("folder.glb", "is a folder"),
    ("missing.glb", "no such file"),
])
def test_bad_scene_file(capsys, bad_files, name, needle):
    path = str(bad_files / name)
    code, _, err = run_cli(capsys, "info", path)
    assert_one_line_error(code, err, path, needle)


@pytest.mark.parametrize("argv,needle", [
    (["--set", "render.exposure=abc"], "render.exposure"),
    (["--set", "render.nothing=1"], "unknown setting 'render.nothing'"),
    (["--set", "nogroup.x=1"], "unknown settings group"),
    (["--set", "render.exposure"], "KEY=VALUE"),
    (["--set", "render.exposure=-1"], "render.exposure"),
    (["--set", "lighting.technique=raytraced"], "one of volumes, tiled, forward"),
    (["--size", "0x10"], "bad size"),
    (["--size", "banana"], "bad size"),
    (["--size", "99999x10"], "bad size"),
    (["--view", "xray"], "render.view"),
    (["--look-from", "1,2"], "--look-from"),
    (["--fov", "500"], "--fov"),
])
def test_bad_options(capsys, tmp_path, argv, needle):
    code, _, err = run_cli(capsys, "render", "demo:cornell", "-o", str(tmp_path / "x.png"), *argv)
    assert_one_line_error(code, err, needle)
    assert not (tmp_path / "x.png").exists()


@pytest.mark.parametrize("argv,needle", [
    (["render", "-o", "x.png", "--ref-samples", "0"], "--ref-samples"),
    (["render", "-o", "x.png", "--stats", "--stats-frames", "-1"], "--stats-frames"),
    (["view", "--frames", "0"], "--frames"),
    (["bench", "lights", "--frames", "0"], "--frames"),
    (["bench", "soak", "--toggle-every", "0"], "--toggle-every"),
    (["bench", "soak", "--resize-every", "x"], "--resize-every"),
])
def test_counts_must_be_positive(capsys, argv, needle):
    """Counts are checked when parsed: a zero once divided by zero deep in a benchmark."""
    code, _, err = run_cli(capsys, *argv)
    assert_one_line_error(code, err, needle, "expected a whole number >= 1")


def test_bad_demo_name_and_option(capsys, tmp_path):
    code, _, err = run_cli(capsys, "info", "demo:nowhere")
    assert_one_line_error(code, err, "demo:nowhere", "unknown demo")
    code, _, err = run_cli(capsys, "info", "demo:cornell?lights=3")
    assert_one_line_error(code, err, "unknown option 'lights'")


def test_bad_settings_file(capsys, tmp_path):
    f = tmp_path / "s.json"
    f.write_text('{"render": {"exposure": "bright"}}')
    code, _, err = run_cli(capsys, "plan", "demo:cornell", "--settings", str(f))
    assert_one_line_error(code, err, str(f), "render.exposure")
    f.write_text("{not json")
    code, _, err = run_cli(capsys, "plan", "demo:cornell", "--settings", str(f))
    assert_one_line_error(code, err, str(f), "JSON")


def test_fifo_does_not_hang(capsys, tmp_path):
    fifo = tmp_path / "pipe.obj"
    os.mkfifo(fifo)
    code, _, err = run_cli(capsys, "info", str(fifo))
    assert_one_line_error(code, err, "not a regular file")


def test_process_exit_code_and_stderr(tmp_path):
    """The real process: exit status 2, one line on stderr, nothing else."""
    proc = subprocess.run([sys.executable, "-m", "viewer", "render", str(tmp_path / "nope.glb"), "-o", str(tmp_path / "o.png")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "no such file" in proc.stderr
    assert proc.stdout == ""


# ---- rough edges a new user met (issue 17) -------------------------------------------------------


def test_closed_pipe_exits_quietly():
    """`viewer plan | head -1` and friends: no BrokenPipeError traceback, whichever run. The six
    runs go at once (the race is the point, and it halves the wait)."""
    runs = [subprocess.Popen(f"{sys.executable} -m viewer {' '.join(argv)} | head -1", shell=True, text=True,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE)
            for argv in (["plan", "demo:cornell"], ["info", "demo:atrium"]) for _ in range(3)]
    for p in runs:
        out, err = p.communicate(timeout=60)
        assert "Traceback" not in err and "BrokenPipe" not in err, err
        assert out.strip()


def test_negative_vector_values_as_people_type_them(capsys, tmp_path):
    code, out, err = run_cli(capsys, "render", "demo:cornell", "-o", str(tmp_path / "a.png"), "--size", "32x18",
                             "--look-from", "-3,2,5", "--look-at", "-0.5,0.5,-1e-1")
    assert code == 0, err
    assert (tmp_path / "a.png").exists()


@pytest.mark.parametrize("argv,needle", [
    (["--fov", "0"], "bad --fov 0"),
    (["--view", ""], "--view"),
])
def test_values_that_were_silently_ignored_are_refused(capsys, tmp_path, argv, needle):
    code, _, err = run_cli(capsys, "render", "demo:cornell", "-o", str(tmp_path / "a.png"), "--size", "32x18", *argv)
    assert_one_line_error(code, err, needle)


def test_stats_frames_without_stats_warns(capsys, tmp_path):
    code, _, err = run_cli(capsys, "render", "demo:cornell", "-o", str(tmp_path / "a.png"), "--size", "32x18",
                           "--stats-frames", "3")
    assert code == 0 and "--stats-frames has no effect without --stats" in err


def test_bench_tables_keep_stdout_for_the_table(capsys, tmp_path):
    code, out, err = run_cli(capsys, "bench", "plan", "demo:cornell", "--size", "32x18", "--frames", "1",
                             "--json", str(tmp_path / "p.json"))
    assert code == 0 and "wrote" not in out and "wrote" in err


def test_a_size_software_gl_cannot_hold_is_refused_at_once(capsys, tmp_path):
    """12000 x 12000 once ran 20 s and ended in a framebuffer traceback."""
    import time

    t0 = time.perf_counter()
    code, _, err = run_cli(capsys, "render", "demo:cornell", "-o", str(tmp_path / "a.png"), "--size", "12000x12000")
    assert time.perf_counter() - t0 < 10
    assert_one_line_error(code, err, "12000x12000", "GiB")


def test_render_creates_its_output_folder(capsys, tmp_path):
    out = tmp_path / "new" / "deeper" / "a.png"
    code, _, err = run_cli(capsys, "render", "demo:cornell", "-o", str(out), "--size", "32x18")
    assert code == 0 and out.exists(), err


def test_missing_material_library_warns(capsys, tmp_path):
    (tmp_path / "t.obj").write_text("mtllib nothere.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\nf 1 2 3\n")
    code, _, err = run_cli(capsys, "render", str(tmp_path / "t.obj"), "-o", str(tmp_path / "a.png"), "--size", "32x18")
    assert code == 0 and "material library 'nothere.mtl' not found" in err


def test_bare_form_is_view(capsys):
    """`viewer demo:cornell` is `viewer view demo:cornell` (a missing scene shows it: no 'invalid choice')."""
    code, _, err = run_cli(capsys, "no-such-scene.glb", "--frames", "1")
    assert_one_line_error(code, err, "no-such-scene.glb")


def test_writer_help_writes_no_file(tmp_path):
    p = subprocess.run([sys.executable, "-m", "viewer.scene.gltf_writer", "--help"], cwd=tmp_path,
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and "usage" in p.stdout and not (tmp_path / "--help").exists()


@pytest.mark.parametrize("name", ["empty.obj", "empty.gltf", "empty.glb"])
def test_an_empty_file_is_refused_whatever_its_format(capsys, tmp_path, name):
    (tmp_path / name).write_bytes(b"")
    code, _, err = run_cli(capsys, "info", str(tmp_path / name))
    assert_one_line_error(code, err, name, "is empty")


def test_info_says_whose_lights_they_are(capsys, tmp_path):
    (tmp_path / "t.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    code, out, _ = run_cli(capsys, "info", str(tmp_path / "t.obj"))
    assert code == 0 and "the viewer's key and fill" in out
    code, out, _ = run_cli(capsys, "info", "demo:atrium")
    assert code == 0 and "the viewer's" not in out


def test_info_says_where_an_unbounded_light_is_cut_off(capsys, tmp_path):
    """Issue 17, item 9: a light without a range is bounded where its falloff ends; info says where."""
    import re

    from viewer.render.lighting.lights import RANGE_CUTOFF
    from viewer.scene import gltf_writer, load_scene

    path = tmp_path / "lights.gltf"
    gltf_writer.write_light_test_scene(path)
    light = next(l for l in load_scene(str(path)).lights if l.name == "unbounded")
    code, out, _ = run_cli(capsys, "info", str(path))
    line = next(l for l in out.splitlines() if "'unbounded'" in l)
    cut = float(re.search(r"cut off at ([0-9.e+-]+)", line).group(1))
    assert code == 0 and "range unbounded" in line
    assert abs(cut - (max(light.color) * light.intensity / RANGE_CUTOFF) ** 0.5) < 1e-3 * cut, (line, light)


def test_ctrl_c_during_a_bench_keeps_the_rows_already_measured(tmp_path):
    """Issue 17, item 10: a real SIGINT once the second row is done (each row is announced on
    stderr): exit 130, the finished rows as a table and in --json, marked interrupted."""
    import json
    import signal
    import subprocess
    import sys

    out_json = tmp_path / "rows.json"
    proc = subprocess.Popen([sys.executable, "-m", "viewer", "bench", "shadows", "demo:spheres", "--size", "64x36",
                             "--frames", "1", "--json", str(out_json)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    seen = []
    while True:
        line = proc.stderr.readline()
        seen.append(line)
        if not line or "row 2 done" in line:
            break
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, "".join(seen) + err
    assert "Traceback" not in err and "interrupted: " in err
    data = json.loads(out_json.read_text())
    assert data["interrupted"] is True and len(data["rows"]) >= 2
    assert all(r["scene"] == "demo:spheres" for r in data["rows"])
    assert out.count("| demo:spheres |") == len(data["rows"])  # the table on stdout has the same rows
