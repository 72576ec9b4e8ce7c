"""Fuzzing the glTF, GLB and OBJ loaders with hypothesis: whatever the bytes, loading either gives a
scene or a SceneError naming the file, in bounded time, without reading outside the scene's
folder. Seeds are made by tests/fuzz_seeds.py (CI has no ../shared); the number of examples is
bounded so that the suite stays quick."""

from __future__ import annotations

import copy
import json
import os
import sys
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

import fuzz_seeds as seeds
from viewer.errors import SceneError
from viewer.scene import load_scene

EXAMPLES = int(os.environ.get("FUZZ_EXAMPLES", "60"))  # more for a local hunt: FUZZ_EXAMPLES=2000
FUZZ = settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                              HealthCheck.too_slow], derandomize=not os.environ.get("FUZZ_EXAMPLES"))
SLOW_SECONDS = 10.0
SECRET = "secret.bin"

# ---- the file system watch: nothing outside the scene's folder is opened ------------------------
_opened: list[str] = []


def _audit(event, args):
    if event == "open" and _opened is not None and isinstance(args[0], (str, Path)):
        _opened.append(str(args[0]))


sys.addaudithook(_audit)


@pytest.fixture
def world(tmp_path):
    """A scene folder, with a secret file beside it that no scene may read."""
    (tmp_path / SECRET).write_bytes(b"not yours" * 8)
    folder = tmp_path / "scene"
    folder.mkdir()
    return folder


def load_checked(path: Path):
    """Load; any failure must be a one-line SceneError naming the file; never slow; never reads
    the secret beside the folder."""
    _opened.clear()
    t0 = time.perf_counter()
    try:
        load_scene(str(path))
    except SceneError as exc:
        text = str(exc)
        assert "\n" not in text and str(path) in text, text
        assert "unexpected" not in text, f"a loader bug surfaced as: {text}"
    finally:
        elapsed = time.perf_counter() - t0
        leaked = [p for p in _opened if p.endswith(SECRET) or p.startswith("/etc")]
        _opened.clear()
    assert elapsed < SLOW_SECONDS, f"{path.name} took {elapsed:.1f} s"
    assert not leaked, f"read outside the scene's folder: {leaked}"


# ---- glTF JSON, mutated ------------------------------------------------------------------------

JSON_VALUES = st.one_of(
    st.none(), st.booleans(), st.integers(min_value=-2**63, max_value=2**64), st.floats(allow_nan=False, allow_infinity=False),
    st.sampled_from(["", "x", "../" + SECRET, "/etc/passwd", "http://example.com/a.bin", "data:,", "data:application/octet-stream;base64,AAAA",
                     "file:///etc/passwd", "..\\" + SECRET, "SCALAR", "VEC3", "BLEND", "CUBICSPLINE"]),
    st.lists(st.integers(min_value=-3, max_value=2**33), max_size=20), st.dictionaries(st.text(max_size=5), st.integers(), max_size=3),
)


def json_paths(tree, prefix=()):
    if isinstance(tree, dict):
        for k, v in tree.items():
            yield prefix + (k,)
            yield from json_paths(v, prefix + (k,))
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            yield prefix + (i,)
            yield from json_paths(v, prefix + (i,))


def mutate(tree, edits):
    out = copy.deepcopy(tree)
    paths = list(json_paths(out))
    for pick, value, delete in edits:
        path = paths[pick % len(paths)]
        node = out
        try:
            for k in path[:-1]:
                node = node[k]
            if delete and isinstance(node, dict):
                node.pop(path[-1], None)
            else:
                node[path[-1]] = value
        except (KeyError, IndexError, TypeError):
            pass  # an earlier edit moved this path
    return out


EDITS = st.lists(st.tuples(st.integers(min_value=0, max_value=10**6), JSON_VALUES, st.booleans()), min_size=1, max_size=4)


@FUZZ
@given(seed=st.sampled_from(["textured", "lights", "skinned", "morphed", "camera"]), edits=EDITS)
def test_mutated_gltf_loads_or_fails_cleanly(world, seed, edits):
    tree = {"textured": seeds.textured_gltf, "lights": seeds.lights_gltf}.get(seed, lambda: seeds.deformed_and_camera_gltfs()[seed])()
    path = world / "fuzz.gltf"
    path.write_text(json.dumps(mutate(tree, edits)))
    load_checked(path)


@FUZZ
@given(parents=st.lists(st.integers(min_value=-1, max_value=60), min_size=1, max_size=60),
       chain=st.sampled_from([0, 100, 2047, 2048, 30_000]))
def test_node_hierarchies_load_or_fail_cleanly(world, parents, chain):
    """Random forests, cycles, two parents, self-parents, and a deep chain appended: a one-line
    error or a scene, quickly (a chain of children was quadratic before)."""
    tree = seeds.textured_gltf()
    n = len(parents) + chain
    nodes = [{"mesh": 0} for _ in range(n)]
    for child, parent in enumerate(parents):
        if 0 <= parent < len(parents):
            nodes[parent].setdefault("children", []).append(child)
    for k in range(len(parents), n - 1):
        nodes[k]["children"] = [k + 1]
    tree["nodes"] = nodes
    tree["scenes"] = [{"nodes": [0] + ([len(parents)] if chain else [])}]
    path = world / "hierarchy.gltf"
    path.write_text(json.dumps(tree))
    load_checked(path)


@FUZZ
@given(edits=st.lists(st.tuples(st.integers(min_value=0, max_value=4000), st.integers(min_value=0, max_value=255)), max_size=12),
       cut=st.one_of(st.none(), st.integers(min_value=0, max_value=4000)),
       header=st.one_of(st.none(), st.tuples(st.sampled_from([8, 12, 16, 20]),
                                             st.sampled_from([0, 1, 3, 2**31, 2**32 - 1, 10**6]))))
def test_mutated_glb_loads_or_fails_cleanly(world, edits, cut, header):
    data = bytearray(seeds.glb_bytes())
    for pos, byte in edits:
        data[pos % len(data)] = byte
    if header is not None:
        at, value = header
        data[at:at + 4] = value.to_bytes(4, "little")
    if cut is not None:
        data = data[: cut % (len(data) + 1)]
    path = world / "fuzz.glb"
    path.write_bytes(bytes(data))
    load_checked(path)


OBJ_LINES = ["f 1 2 99999999", "f 0 0 0", "f -99 1 2", "v nan inf 1", "v 1e308 1e308 1e308", "vt", "vn 0 0",
             "f 1/9/9 2/9/9 3/9/9", "usemtl nothere", f"mtllib ../{SECRET}", "mtllib /etc/passwd", "mtllib missing.mtl",
             "f", "f 1", "o", "g x y z", "v 1 2", "l 1 2", "p 1", "s 1", "f 1//1 2//1 3//1 4//1 5//1", "f a b c",
             "v 1 2 3 4 5 6 7", "vt 0.5", "f 1/1/1 2/2/2 3/3/3 4/4/4 5/5/5 1/1/1", "\ufeffv 0 0 0", "#" * 5000]
MTL_LINES = ["map_Kd missing.png", f"map_Kd ../{SECRET}", "map_Kd /etc/passwd", "Kd nan 1 1", "Kd 1", "Ns -5",
             "newmtl", "map_Bump box.png", "d 0.5", "Ke 100 100 100", "map_Kd broken.png"]


@FUZZ
@given(obj=st.lists(st.tuples(st.integers(min_value=0, max_value=100), st.sampled_from(OBJ_LINES), st.sampled_from(["insert", "delete", "cut"])),
                    min_size=1, max_size=5),
       mtl=st.lists(st.sampled_from(MTL_LINES), max_size=3))
def test_mutated_obj_loads_or_fails_cleanly(world, obj, mtl):
    lines = seeds.OBJ_TEXT.splitlines()
    for at, line, op in obj:
        k = at % (len(lines) + 1)
        if op == "insert" or not lines:
            lines.insert(k, line)
        elif op == "delete":
            del lines[k % len(lines)]
        else:
            lines[k % len(lines)] = lines[k % len(lines)][: at % 7]
    (world / "broken.png").write_bytes(b"\x89PNG\r\n\x1a\n broken")
    path = seeds.write_obj(world, "\n".join(lines) + "\n", seeds.MTL_TEXT + "\n".join(mtl) + "\n")
    load_checked(path)


@FUZZ
@given(data=st.binary(max_size=2000), suffix=st.sampled_from([".gltf", ".glb", ".obj"]))
def test_random_bytes_fail_cleanly(world, data, suffix):
    path = world / f"random{suffix}"
    path.write_bytes(data)
    load_checked(path)
