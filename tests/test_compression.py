"""Compressed glTF against the same file uncompressed: the decoded vertices against the codec's
quantisation, and the G-buffer of each against the other's.

The compressed files are made here with the codecs' own encoders (tests/codec_files.py): Draco
(DracoPy), meshopt in both extensions, every mode (ATTRIBUTES, TRIANGLES, INDICES) and filter
(EXPONENTIAL positions and key frames, OCTAHEDRAL normals, QUATERNION rotations, COLOR colours)
with KHR_mesh_quantization types, KTX2 (alktx2: ETC1S and UASTC), WebP and AVIF (Pillow). Bounds
come from the codecs, not from the viewer:
- positions: Draco's grid step, range / (2^bits - 1), half of it per axis; meshopt's exponential
  filter, 2^-14 of the largest coordinate (a 15-bit signed mantissa);
- normals: the largest angle the codec itself gives to 2,000 random unit vectors it encodes and
  decodes;
- texels: the viewer's KTX2 texels equal alktx2's own decoder's (both are Basis Universal's
  transcoder) within 1/255, and their error against the original is the codec's.
In the G-buffer (240x135, silhouettes left out) positions must agree within twice the vertex bound
at p99, normals within the codec's angle plus the G-buffer's own 0.05 degrees, and albedo within the
codec's error."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import ndimage
from scipy.spatial import cKDTree

import codec_files as cf
from viewer.render.gpu.export import gbuffer_arrays
from viewer.render.settings import Settings
from viewer.scene import load_scene
from viewer.scene.gltf_builder import GltfBuilder
from viewer.scene.model import Camera

SIZE = (240, 135)
TIMES = (0.0, 0.7)  # the second node turns: at 0.7 s its rotation is interpolated from filtered keys
GBUFFER_NORMAL_DEG = 0.05  # what the G-buffer's own octahedral RG16 normals add


def sphere_scene() -> dict:
    """Two UV spheres with normals, UVs, vertex colours and a detailed base-colour texture; the
    second turns about +Y over 2 s."""
    b = GltfBuilder()
    n_lat, n_lon = 24, 48
    theta, phi = np.meshgrid(np.linspace(0, np.pi, n_lat + 1), np.linspace(0, 2 * np.pi, n_lon + 1), indexing="ij")
    normals = np.stack([np.sin(theta) * np.cos(phi), np.cos(theta), np.sin(theta) * np.sin(phi)], -1).reshape(-1, 3)
    positions = normals * 1.3 + np.array([0.2, -0.1, 0.3])
    uvs = np.stack([phi / (2 * np.pi), theta / np.pi], -1).reshape(-1, 2)
    colors = np.concatenate([0.5 + 0.5 * normals, np.ones((len(normals), 1))], 1)
    faces = []
    for i in range(n_lat):
        for j in range(n_lon):
            a, c = i * (n_lon + 1) + j, (i + 1) * (n_lon + 1) + j
            faces += [(a, a + 1, c), (a + 1, c + 1, c)]
    y, x = np.mgrid[0:128, 0:256]
    pixels = np.stack([(x * 7) % 256, (y * 5 + x) % 256, ((x // 16 + y // 16) % 2) * 200 + 30, np.full_like(x, 255)], -1)
    texture = b.texture(pixels.astype(np.uint8))
    material = b.material(pbrMetallicRoughness={"baseColorTexture": {"index": texture}, "metallicFactor": 0.0})
    attrs = {"POSITION": b.accessor(positions), "NORMAL": b.accessor(normals), "TEXCOORD_0": b.accessor(uvs),
             "COLOR_0": b.accessor(colors)}
    mesh = b.mesh([{"attributes": attrs, "indices": b.indices(np.array(faces)), "material": material}])
    b.node(root=True, mesh=mesh)
    spin = b.node(root=True, mesh=mesh, translation=[3.0, 0.0, 0.0])
    b.animate(spin, "rotation", [0.0, 1.0, 2.0], [[0, np.sin(a / 2), 0, np.cos(a / 2)] for a in (0.0, 1.3, 2.6)])
    return b.tree()


BASE = sphere_scene()


def write(tmp_path, name: str, tree: dict):
    path = tmp_path / f"{name}.gltf"
    path.write_text(json.dumps(tree))
    return path


def world_vertices(scene) -> tuple[np.ndarray, np.ndarray]:
    """The first instance's mesh: positions in the file's mesh space (the loader's centring undone), normals."""
    inst = scene.instances[0]
    mesh = scene.meshes[inst.mesh]
    return mesh.positions.astype(np.float64) + inst.offset[:3, 3], mesh.normals.astype(np.float64)


def angles(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a = a / np.linalg.norm(a, axis=1, keepdims=True)
    b = b / np.linalg.norm(b, axis=1, keepdims=True)
    return np.degrees(np.arccos(np.clip(np.sum(a * b, axis=1), -1.0, 1.0)))


def unit_vectors(n: int = 2000) -> np.ndarray:
    v = np.random.default_rng(7).normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def draco_normal_angle(bits: int) -> float:
    """The largest angle Draco itself gives to unit normals at `bits` (its own round trip)."""
    import DracoPy

    n = unit_vectors()
    points = np.random.default_rng(1).random((len(n), 3))
    faces = np.arange(len(n) - len(n) % 3).reshape(-1, 3)
    back = DracoPy.decode(DracoPy.encode(points, faces, normals=n, normal_quantization_bits=bits, preserve_order=True))
    return float(angles(back.normals, n).max())


def meshopt_normal_angle() -> float:
    """The largest angle meshopt's 8-bit octahedral filter gives to unit normals (its own round trip)."""
    import meshopt

    n = unit_vectors()
    rows = meshopt.encode_filter_oct(np.concatenate([n, np.ones((len(n), 1))], 1).astype(np.float32), 4, 8)
    back = meshopt.decode_gltf_buffer(meshopt.encode_gltf_buffer(rows, "ATTRIBUTES"), len(n), 4, "ATTRIBUTES", "OCTAHEDRAL")
    return float(angles(back.view(np.int8).reshape(-1, 4)[:, :3].astype(np.float64), n).max())


# ---- the decoded vertices ---------------------------------------------------------------------------

@pytest.mark.parametrize("variant", ["draco", "meshopt_ext", "meshopt_khr"])
def test_decoded_vertices_are_within_the_codec_quantisation(tmp_path, variant):
    base_p, base_n = world_vertices(load_scene(str(write(tmp_path, "base", BASE))))
    if variant == "draco":
        tree = cf.draco(BASE, position_bits=14, normal_bits=10)
        extent = base_p.max(axis=0) - base_p.min(axis=0)
        position_bound = float(np.linalg.norm(extent / (2**14 - 1) / 2.0))  # half a grid step on each axis
        normal_bound = draco_normal_angle(10)
    else:
        tree = cf.meshopt(BASE, "EXT_meshopt_compression" if variant == "meshopt_ext" else "KHR_meshopt_compression",
                          "TRIANGLES" if variant == "meshopt_ext" else "INDICES")
        position_bound = float(np.sqrt(3.0) * np.abs(base_p).max() * 2.0**-14)
        normal_bound = meshopt_normal_angle()
    scene = load_scene(str(write(tmp_path, variant, tree)))
    assert scene.warnings == [], scene.warnings
    assert scene.decode_seconds.get("draco" if variant == "draco" else "meshopt", 0.0) > 0.0  # `viewer info` reports it
    p, n = world_vertices(scene)
    assert len(p) == len(base_p) and scene.triangle_count == load_scene(str(tmp_path / "base.gltf")).triangle_count
    dist, nearest = cKDTree(base_p).query(p)  # Draco keeps its own vertex order; the sphere's seam repeats points
    same = np.isclose(dist, 0.0, atol=position_bound * 4)
    assert same.all(), f"{(~same).sum()} vertices are not near any original one"
    assert dist.max() <= position_bound, (dist.max(), position_bound)
    normal_error = np.array([angles(n[k: k + 1], base_n[np.flatnonzero(np.linalg.norm(base_p - p[k], axis=1) <=
                                                                          position_bound * 4)]).min()
                             for k in range(len(p))])
    assert normal_error.max() <= normal_bound + 1e-6, (normal_error.max(), normal_bound)


def test_meshopt_colours_rotations_and_key_times_survive_their_filters(tmp_path):
    """The COLOR filter (KHR only), QUATERNION rotations and EXPONENTIAL key times against the file's
    own values: 8-bit colour steps, 16-bit quaternion components, 15-bit mantissas."""
    base = load_scene(str(write(tmp_path, "base", BASE)))
    khr = load_scene(str(write(tmp_path, "khr", cf.meshopt(BASE, "KHR_meshopt_compression", "INDICES"))))
    colours_base = base.meshes[0].colors
    _, nearest = cKDTree(world_vertices(base)[0]).query(world_vertices(khr)[0])
    assert np.abs(khr.meshes[0].colors - colours_base[nearest]).max() <= 2.0 / 255  # a YCoCg round trip at 8 bits: up to 1.5 steps
    a, b = base.node_graph.channels[0].sampler, khr.node_graph.channels[0].sampler
    assert np.abs(a.times - b.times).max() <= 2.0 * 2.0**-14
    qa, qb = a.values / np.linalg.norm(a.values, axis=1, keepdims=True), b.values / np.linalg.norm(b.values, axis=1, keepdims=True)
    assert np.abs(np.abs(np.sum(qa * qb, axis=1)) - 1.0).max() < 1e-6  # within 16-bit steps: cos(angle) ~ 1


# ---- the G-buffer ----------------------------------------------------------------------------------

def gbuffers(renderer, path, camera) -> list[dict]:
    s = Settings()
    s.render.view = "albedo"  # the G-buffer alone
    s.materials.normal_maps = False
    scene = load_scene(str(path))
    return [gbuffer_arrays(renderer.render(scene, camera, s, time=t)) for t in TIMES]


def compare(a: dict, b: dict) -> dict:
    hit_a, hit_b = np.isfinite(a["depth"]), np.isfinite(b["depth"])
    edge = ndimage.binary_dilation(hit_a != ndimage.binary_erosion(hit_a), iterations=1)
    inner = hit_a & hit_b & ~edge
    srgb = lambda x: 255.0 * np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(np.maximum(x, 0.0), 1 / 2.4) - 0.055)
    texel = np.abs(srgb(a["albedo"][inner]) - srgb(b["albedo"][inner]))
    return {"coverage": float((hit_a != hit_b).sum() / hit_a.sum()), "inner": int(inner.sum()),
            "position_p99": float(np.percentile(np.linalg.norm(a["position"][inner] - b["position"][inner], axis=1), 99)),
            "normal_p99": float(np.percentile(angles(a["normal"][inner], b["normal"][inner]), 99)),
            "albedo_mean": float(texel.mean()), "albedo_p99": float(np.percentile(texel, 99))}


@pytest.fixture(scope="module")
def reference(gl, tmp_path_factory):
    from viewer.render.renderer import Renderer

    folder = tmp_path_factory.mktemp("compression")
    base = load_scene(str(write(folder, "base", BASE)))
    camera = Camera.framing(base.clip_bounds(), aspect=SIZE[0] / SIZE[1])
    renderer = Renderer(gl, SIZE)
    yield folder, camera, gbuffers(renderer, folder / "base.gltf", camera), renderer
    renderer.release()


@pytest.mark.parametrize("variant", ["draco", "meshopt_ext", "meshopt_khr"])
def test_compressed_geometry_draws_the_same_gbuffer(reference, variant):
    folder, camera, ref, renderer = reference
    lo, hi = np.array(BASE["accessors"][0]["min"]), np.array(BASE["accessors"][0]["max"])
    if variant == "draco":
        tree, position_bound, normal_bound = cf.draco(BASE), float(np.linalg.norm((hi - lo) / (2**14 - 1) / 2)), draco_normal_angle(10)
    else:
        ext = "EXT_meshopt_compression" if variant == "meshopt_ext" else "KHR_meshopt_compression"
        tree = cf.meshopt(BASE, ext, "TRIANGLES" if variant == "meshopt_ext" else "INDICES")
        position_bound, normal_bound = float(np.sqrt(3.0) * np.abs(np.r_[lo, hi]).max() * 2.0**-14), meshopt_normal_angle()
    for t, a, b in zip(TIMES, ref, gbuffers(renderer, write(folder, variant, tree), camera)):
        e = compare(a, b)
        assert e["inner"] > 2500, e
        assert e["coverage"] <= 0.002, (variant, t, e)
        assert e["position_p99"] <= 2.0 * position_bound, (variant, t, e, position_bound)
        assert e["normal_p99"] <= normal_bound + GBUFFER_NORMAL_DEG, (variant, t, e, normal_bound)
        assert e["albedo_p99"] <= 2.0, (variant, t, e)  # vertex colours at 8 bits, UVs at 12 or 16


def codec_error(original: np.ndarray, decoded: np.ndarray) -> tuple[float, float]:
    d = np.abs(original.astype(np.float64) - decoded.astype(np.float64))[..., :3]
    return float(d.mean()), float(np.percentile(d, 99))


@pytest.mark.parametrize("variant", ["webp_lossless", "webp", "avif", "ktx2_uastc", "ktx2_etc1s"])
def test_compressed_textures_draw_the_same_gbuffer(reference, variant):
    folder, camera, ref, renderer = reference
    import io

    from PIL import Image

    original = np.asarray(Image.open(io.BytesIO(cf._doc(BASE).image_bytes(0))).convert("RGBA"))
    makers = {"webp_lossless": lambda: cf.webp(BASE, lossless=True), "webp": lambda: cf.webp(BASE, quality=90),
              "avif": lambda: cf.avif(BASE, quality=90), "ktx2_uastc": lambda: cf.ktx2(BASE, "uastc"),
              "ktx2_etc1s": lambda: cf.ktx2(BASE, "etc1s")}
    path = write(folder, variant, makers[variant]())
    scene = load_scene(str(path))
    assert scene.warnings == [], scene.warnings
    texels = scene.materials[0].base_color_texture.pixels
    assert texels.shape == original.shape
    if variant.startswith("ktx2"):  # the codec's own decoder, independent of the viewer's transcoder
        import alktx2

        ktx = cf.ktx2_bytes(original, variant.split("_")[1])
        png, _ = alktx2.decode_ktx2_to_bytes(ktx, format="png")
        own = np.asarray(Image.open(io.BytesIO(png)).convert("RGBA"))
        assert np.abs(own.astype(int) - texels.astype(int)).max() <= 1
        mean, p99 = codec_error(original, own)
    else:
        mean, p99 = codec_error(original, np.asarray(Image.open(io.BytesIO(cf._doc(json.loads(path.read_text()))
                                                                          .image_bytes(1))).convert("RGBA")))
    assert codec_error(original, texels) == pytest.approx((mean, p99), abs=1.0)
    for a, b in zip(ref, gbuffers(renderer, path, camera)):
        e = compare(a, b)
        assert e["position_p99"] == 0.0 and e["coverage"] == 0.0, e
        # Filtered texels: their error is at most the codec's own, on average and at p99.
        assert e["albedo_mean"] <= mean + 0.5 and e["albedo_p99"] <= p99 + 2.0, (variant, e, mean, p99)
        if variant == "webp_lossless":
            assert e["albedo_p99"] == 0.0


def test_an_unreadable_extension_image_falls_back_to_the_core_source(tmp_path):
    """A KTX2 image that does not decode, beside a PNG `source` (as the spec allows a writer to
    keep): the PNG is drawn, with one warning naming both."""
    scene = load_scene(str(write(tmp_path, "fallback", cf.ktx2(BASE, "uastc", keep_fallback=True, corrupt=True))))
    base = load_scene(str(write(tmp_path, "base", BASE)))
    assert np.array_equal(scene.materials[0].base_color_texture.pixels, base.materials[0].base_color_texture.pixels)
    assert len(scene.warnings) == 1 and "/textures/0: image 1" in scene.warnings[0] and "image 0" in scene.warnings[0] \
        and "is used instead" in scene.warnings[0], scene.warnings
    alone = load_scene(str(write(tmp_path, "alone", cf.ktx2(BASE, "uastc", keep_fallback=False, corrupt=True))))
    assert len(alone.warnings) == 1 and "a baseColor placeholder is used" in alone.warnings[0], alone.warnings


def test_the_meshopt_fallback_buffer_is_never_read(tmp_path):
    """glTF Transform's `meshopt` output: the compressed views' own buffer is a fallback without
    data (its byteLength says how large the decoded data is); it used to be refused before the
    extension was looked at ("buffers[1]: declares 63656 bytes but has 45448")."""
    tree = cf.meshopt(BASE)
    fallback = tree["buffers"][2]
    assert "uri" not in fallback and fallback["extensions"]["EXT_meshopt_compression"]["fallback"]
    assert load_scene(str(write(tmp_path, "meshopt", tree))).triangle_count == load_scene(str(write(tmp_path, "base", BASE))).triangle_count


def test_decoders_are_imported_only_for_files_that_need_them():
    """Start-up must not pay for the codecs: a plain file loads without importing any of them."""
    import subprocess
    import sys

    script = f"""
import json, pathlib, sys, tempfile
from viewer.scene import load_scene
p = pathlib.Path(tempfile.mkdtemp()) / "a.gltf"
p.write_text({json.dumps(json.dumps(BASE))})
load_scene(str(p))
import viewer.cli, viewer.render.renderer
print(sorted(m for m in ("DracoPy", "meshopt", "opengl_basisu", "alktx2") if m in sys.modules))
"""
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]", out


def test_viewer_info_reports_the_decoding_time(tmp_path, capsys):
    from viewer.cli import main

    path = write(tmp_path, "draco", cf.ktx2(cf.draco(BASE), "etc1s"))
    assert main(["info", str(path)]) == 0
    line = next(l for l in capsys.readouterr().out.splitlines() if l.startswith("decoded at load: "))
    assert "draco " in line and "ktx2 " in line and line.endswith(" ms"), line
