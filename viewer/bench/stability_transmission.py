"""The hard cases of light through surfaces (listed in viewer/bench/stability.py): bad or extreme
transmission, volume and ior values, each repaired or refused at load with one line, then drawn
as glass in the transmission furnace (a uniform environment of radiance 1 drawn as the
background), where clear glass must vanish. Extremes that are valid (a thickness of 1e30, an
attenuation distance of 1e-30, a 3 x 5 transmission texture) must stay finite in every target.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np

from viewer.bench.stability_checks import SIZE
from viewer.scene.model import Camera

GLASS = {"KHR_materials_transmission": {"transmissionFactor": 1.0}}
BAD = {  # name -> the material's extensions (with GLASS); each is repaired or refused at load
    "negative thickness": {"KHR_materials_volume": {"thicknessFactor": -1.0}},
    "NaN thickness": {"KHR_materials_volume": {"thicknessFactor": float("nan")}},
    "attenuation distance 0": {"KHR_materials_volume": {"thicknessFactor": 1.0, "attenuationDistance": 0.0}},
    "ior 0.5": {"KHR_materials_ior": {"ior": 0.5}},
    "NaN ior": {"KHR_materials_ior": {"ior": float("nan")}},
}
EXTREME = {  # valid, but far from what the shaders usually see
    "thickness 1e30": {"KHR_materials_volume": {"thicknessFactor": 1e30}},
    "attenuation distance 1e-30": {"KHR_materials_volume": {"thicknessFactor": 1.0, "attenuationDistance": 1e-30,
                                                            "attenuationColor": [0.5, 0.5, 0.5]}},
    "ior 1e6": {"KHR_materials_ior": {"ior": 1e6}},
}
CLEAR = ("thickness 1e30", "ior 1e6")  # extremes that leave the glass clear (the third absorbs everything)
CAMERA = Camera(position=(0.0, 0.0, 3.2), target=(0.0, 0.0, 0.0), fov_y=45.0, near=0.05, far=20.0)


def glass_file(folder: Path, name: str, extensions: dict, texture: np.ndarray | None = None) -> Path:
    """A unit glass sphere with `extensions` (and a transmission texture of `texture`)."""
    from viewer.scene import shapes
    from viewer.scene.gltf_builder import GltfBuilder

    b = GltfBuilder()
    ext = json.loads(json.dumps({**GLASS, **extensions}))
    if texture is not None:
        ext["KHR_materials_transmission"]["transmissionTexture"] = {"index": b.texture(texture)}
    material = b.material(pbrMetallicRoughness={"baseColorFactor": [1, 1, 1, 1], "metallicFactor": 0.0, "roughnessFactor": 0.0},
                          extensions=ext)
    b.shape(shapes.sphere(1.0, 48, 24), material)
    tree = b.tree()
    tree["extensionsUsed"] = sorted(ext)
    path = folder / f"{name.replace(' ', '_')}.gltf"
    path.write_text(json.dumps(tree))  # (json writes NaN, as a broken exporter would)
    return path


def furnace_scene(path: Path):
    from viewer.scene import load_scene

    sc = load_scene(str(path))
    sc.lights = []
    sc.ambient_color, sc.ambient_intensity = (1.0, 1.0, 1.0), 1.0
    return sc


def furnace_settings():
    from viewer.bench.ibl import environment_only

    return environment_only("uniform", lighting__environment_background=True)


def vanishing_error(session, scene) -> float:
    """Mean |glass - background| in 1/255 over the sphere's disc, in the transmission furnace."""
    image = session.render(scene, CAMERA, furnace_settings()).image()[..., :3].astype(int)
    h, w = image.shape[:2]
    yy, xx = np.mgrid[:h, :w]
    radius = h / 2 / np.tan(np.radians(22.5)) / np.sqrt(3.2 ** 2 - 1.0)
    disc = (xx + 0.5 - w / 2) ** 2 + (yy + 0.5 - h / 2) ** 2 < (radius - 1) ** 2
    background = np.median(image[~disc], axis=0)
    return float(np.abs(image[disc] - background).max(axis=-1).mean())


def bad_transmission(session):
    frames, notes, worst = [], [], 0.0
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for name, ext in BAD.items():
            sc = furnace_scene(glass_file(folder, name, ext))
            said = [w for w in sc.warnings if any(k in w for k in ("thickness", "attenuation", "ior"))]
            notes.append(f"{name}: {len(said)} line")
            worst = max(worst, vanishing_error(session, sc), 0.0 if len(said) == 1 else float("inf"))
            frames.append((sc, CAMERA, SIZE))
        for name, ext in EXTREME.items():
            sc = furnace_scene(glass_file(folder, name, ext))
            if name in CLEAR:  # still clear glass: it must still vanish
                worst = max(worst, vanishing_error(session, sc))
            frames.append((sc, CAMERA, SIZE))
        texture = np.full((5, 3, 4), 255, np.uint8)  # any size is a valid texture
        sc = furnace_scene(glass_file(folder, "odd texture", {}, texture))
        worst = max(worst, vanishing_error(session, sc))
        frames.append((sc, CAMERA, SIZE))
    return worst, frames, "; ".join(notes)


def cases(Case) -> list:
    return [
        Case("transmission_bad_input", "bad and extreme thickness, attenuation distance, ior; a 3 x 5 transmission texture",
             "transmission furnace: mean |glass - background| /255", 2.0, bad_transmission),
    ]
