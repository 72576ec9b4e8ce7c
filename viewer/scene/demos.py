"""Built-in scenes made by the project's own code: demo:atrium (the default), demo:cornell,
demo:spheres, demo:instances. Each comes with a camera and a light rig.

A demo name may carry options, `demo:atrium?lights=1024` (see `DEMO_OPTIONS`).
"""

from __future__ import annotations

from collections import Counter, defaultdict
from urllib.parse import parse_qsl

import numpy as np

from viewer.errors import SceneError
from viewer.scene import shapes, textures, transforms
from viewer.scene.geometry import build_mesh, merge
from viewer.scene.model import Camera, Instance, Light, Material, Scene


class SceneBuilder:
    """Collects parts per material and turns them into one mesh per material."""

    def __init__(self, name: str):
        self.scene = Scene(name=name)
        self._parts: dict[int, list] = defaultdict(list)
        self._by_name: dict[str, int] = {}

    def material(self, name: str, **kw) -> int:
        self.scene.materials.append(Material(name=name, **kw))
        self._by_name[name] = len(self.scene.materials) - 1
        return self._by_name[name]

    def add(self, material: int, part, matrix: np.ndarray | None = None) -> None:
        self._parts[material].append(shapes.place(part, matrix) if matrix is not None else part)

    def light(self, **kw) -> None:
        self.scene.lights.append(Light(**kw))

    def build(self) -> Scene:
        repairs: Counter = Counter()
        for mat, parts in self._parts.items():
            p, n, uv, f = merge(parts)
            # Vertices are stored relative to the part's centre: float32 keeps its precision.
            center = (p.min(axis=0) + p.max(axis=0)) / 2.0
            mesh = build_mesh(self.scene.materials[mat].name, p - center, f, n, uv, material=mat, repairs=repairs)
            self.scene.meshes.append(mesh)
            self.scene.instances.append(Instance(len(self.scene.meshes) - 1, transforms.translation(center), mesh.name))
        self.scene.repairs = {k: v for k, v in repairs.items() if v}
        return self.scene


def _rot_y(deg: float) -> np.ndarray:
    return transforms.rotation_axis_angle((0, 1, 0), np.radians(deg))


def _at(x, y, z, rot_deg: float = 0.0, scale=1.0) -> np.ndarray:
    return transforms.translation((x, y, z)) @ _rot_y(rot_deg) @ transforms.scaling(scale)


# ---------------------------------------------------------------------------------------------
# demo:atrium
# ---------------------------------------------------------------------------------------------


def atrium(options: dict) -> Scene:
    """A courtyard in the spirit of Sponza: a stone floor, two storeys of columns and arches
    on both long sides with galleries behind them, hanging cloth, a fountain and props."""
    b = SceneBuilder("demo:atrium")
    floor_albedo, floor_normal, _ = textures.floor_tiles(512, 4, seed=11)
    floor = b.material("floor", base_color_texture=floor_albedo, normal_texture=floor_normal, roughness=0.55)
    stone = b.material(
        "stone", base_color_texture=textures.tinted("stone", textures.value_noise(256, 5, 21), (0.45, 0.41, 0.35), (0.72, 0.67, 0.58)),
        roughness=0.7,
    )
    plaster = b.material(
        "plaster", base_color_texture=textures.tinted("plaster", textures.value_noise(256, 4, 22), (0.55, 0.42, 0.30), (0.75, 0.62, 0.47)),
        roughness=0.85,
    )
    red = b.material("cloth_red", base_color_texture=textures.fabric(128, (0.55, 0.06, 0.05), 31), roughness=0.9, double_sided=True)
    blue = b.material("cloth_blue", base_color_texture=textures.fabric(128, (0.06, 0.12, 0.45), 32), roughness=0.9, double_sided=True)
    green = b.material("cloth_green", base_color_texture=textures.fabric(128, (0.08, 0.33, 0.10), 33), roughness=0.9, double_sided=True)
    wood = b.material("wood", base_color_texture=textures.wood(256, 34), roughness=0.6)
    terracotta = b.material("terracotta", base_color=(0.55, 0.23, 0.12, 1.0), roughness=0.6)
    bronze = b.material("bronze", base_color=(0.80, 0.55, 0.30, 1.0), metallic=1.0, roughness=0.3)
    water = b.material("water", base_color=(0.02, 0.05, 0.07, 1.0), roughness=0.05)
    lamp = b.material("lamp_glow", base_color=(1.0, 0.8, 0.5, 1.0), emissive=(1.0, 0.62, 0.28), emissive_strength=6.0, roughness=0.5)

    half_x, half_z, gallery = 12.0, 6.0, 3.0  # courtyard half sizes and gallery depth (m)
    storeys = [(0.0, 4.0, 5.5), (5.9, 3.3, 4.3)]  # (floor y, column height, arch-top y above floor)
    bay = 3.0
    xs = np.arange(-half_x + bay / 2, half_x, bay)  # column positions along x
    col_r = 0.28

    b.add(floor, shapes.quad((-half_x, 0, half_z + gallery), (2 * half_x, 0, 0), (0, 0, -2 * (half_z + gallery)), 0.25, (8, 6)))
    for side in (-1.0, 1.0):
        zc = side * half_z
        zb = side * (half_z + gallery)
        # Back wall of the galleries, full height.
        wall_h = 11.0
        # Faces the courtyard: -Z on the +Z side, +Z on the -Z side.
        if side > 0:
            b.add(plaster, shapes.quad((half_x, 0, zb), (-2 * half_x, 0, 0), (0, wall_h, 0), 0.5, (4, 2)))
        else:
            b.add(plaster, shapes.quad((-half_x, 0, zb), (2 * half_x, 0, 0), (0, wall_h, 0), 0.5, (4, 2)))
        for level, (y0, col_h, arch_top) in enumerate(storeys):
            r = col_r * (1.0 if level == 0 else 0.8)
            for x in xs:
                shaft = shapes.lathe([(r * 1.35, 0.0), (r * 1.35, 0.25), (r * 1.05, 0.32), (r, 0.4), (r * 0.92, col_h - 0.35),
                                      (r * 1.2, col_h - 0.15), (r * 1.5, col_h - 0.05), (r * 1.5, col_h)], 20, 0.5)
                b.add(stone, shaft, _at(x, y0, zc))
                b.add(stone, shapes.box((r * 3.2, 0.12, r * 3.2)), _at(x, y0 + col_h + 0.06, zc))
            # Arches between neighbouring columns, and a solid spandrel up to the next floor.
            spring = y0 + col_h + 0.12
            span = bay - 2 * col_r * 1.2
            top = (storeys[level + 1][0] if level + 1 < len(storeys) else y0 + arch_top + 1.0) - spring
            for x in np.concatenate([[xs[0] - bay], xs]) + bay / 2:
                if abs(x) > half_x:
                    continue
                panel = shapes.arch_panel(bay, top, span / 2, 0.5, 18, 0.5)
                b.add(stone, panel, _at(x, spring, zc))
            # Gallery floor/ceiling slab above this storey.
            slab_y = y0 + col_h + 0.12 + top
            b.add(stone, shapes.box((2 * half_x, 0.3, gallery + 0.5), (0, 0, 0), 0.5), _at(0, slab_y - 0.15, side * (half_z + gallery / 2)))
        # A cornice on top of the upper arcade.
        b.add(stone, shapes.box((2 * half_x, 0.4, 0.9), (0, 0, 0), 0.5), _at(0, 11.0 + 0.2, zc))
    # End walls close the courtyard, facing inwards.
    b.add(plaster, shapes.quad((-half_x, 0, half_z + gallery), (0, 0, -2 * (half_z + gallery)), (0, 11.4, 0), 0.5, (2, 2)))
    b.add(plaster, shapes.quad((half_x, 0, -half_z - gallery), (0, 0, 2 * (half_z + gallery)), (0, 11.4, 0), 0.5, (2, 2)))

    # Cloth: banners hanging in the upper arcade on the far side, drapes in the lower one.
    cloths = [red, blue, green]
    for i, x in enumerate(xs[1:-1:2]):
        b.add(cloths[i % 3], shapes.cloth(1.7, 3.4, folds=3, amplitude=0.07, sag=0.12), _at(x + bay / 2, 10.3, -half_z + 0.05))
    for i, x in enumerate(xs[::3]):
        b.add(cloths[(i + 1) % 3], shapes.cloth(2.0, 2.2, folds=5, amplitude=0.1, sag=0.05), _at(x + bay / 2, 4.9, half_z - 0.1, 180))

    # Fountain in the centre.
    basin = shapes.lathe([(0.0, 0.0), (2.0, 0.0), (2.0, 0.6), (1.85, 0.6), (1.85, 0.25), (0.0, 0.25)], 48, 0.5)
    b.add(stone, basin)
    b.add(water, shapes.disc(1.85, 0.5, +1, 48))
    b.add(stone, shapes.lathe([(0.35, 0.25), (0.25, 0.6), (0.2, 1.6), (0.3, 1.8), (0.9, 1.95), (0.95, 2.1), (0.6, 2.05), (0.0, 2.0)], 32, 0.5))
    b.add(bronze, shapes.sphere(0.3, 24, 12), _at(0, 2.35, 0))

    # Urns on plinths, crates, and lamps on the lower columns.
    urn = [(0.0, 0.0), (0.18, 0.0), (0.22, 0.1), (0.35, 0.35), (0.38, 0.55), (0.25, 0.85), (0.16, 0.95), (0.2, 1.05), (0.0, 1.0)]
    for x, z in [(-7.5, -3.5), (-7.5, 3.5), (7.5, -3.5), (7.5, 3.5)]:
        b.add(stone, shapes.box((0.8, 0.8, 0.8)), _at(x, 0.4, z))
        b.add(terracotta, shapes.lathe(urn, 28, 0.5), _at(x, 0.8, z, scale=1.1))
    for (x, y, z, size, rot) in [(9.6, 0.45, -4.6, 0.9, 10), (10.5, 0.35, -3.6, 0.7, 35), (9.7, 1.2, -4.5, 0.6, 60)]:
        b.add(wood, shapes.box((size, size, size)), _at(x, y, z, rot))
    for i, x in enumerate(xs):
        for side in (-1, 1):
            b.add(lamp, shapes.sphere(0.12, 12, 6), _at(x, 3.0, side * (half_z - 0.45)))
            b.light(type="point", position=(x, 3.0, side * (half_z - 0.45)), color=(1.0, 0.62, 0.3), intensity=6.0, range=6.0, name=f"lamp{i}{'ns'[side > 0]}")

    b.light(type="directional", direction=tuple(_normal((0.35, -1.0, -0.45))), color=(1.0, 0.93, 0.82), intensity=3.0, name="sun")
    for i, (x, z) in enumerate([(-4.0, -7.5), (4.0, 7.5)]):
        target = np.array([0.0, 1.0, 0.0])
        pos = np.array([x, 8.6, z])
        b.light(type="spot", position=tuple(pos), direction=tuple(_normal(target - pos)), color=(0.75, 0.85, 1.0),
                intensity=60.0, range=16.0, inner_cone=np.radians(14), outer_cone=np.radians(22), name=f"spot{i}")
    scene = b.build()
    scene.ambient_color, scene.ambient_intensity = (0.55, 0.65, 0.85), 0.35
    scene.camera = Camera(position=(-10.5, 2.6, 3.2), target=(4.0, 3.4, -2.2), fov_y=60.0, near=0.1, far=60.0)
    if "lights" in options:
        set_light_count(scene, options["lights"])
    return scene


# Where the many-light rigs move (a box) and their light ranges, sized so that at 1,024 lights
# a visible surface point of the default view lies within range of 4 to 8 lights (5.0 for the
# atrium, 6.0 for the spheres at 1280x720, measured by `viewer bench lights`).
LIGHT_RIGS = {
    "demo:atrium": ((-11.5, 0.2, -8.8), (11.5, 10.5, 8.8), (1.2, 3.0)),
    "demo:spheres": ((-3.8, -2.5, -1.8), (3.8, 3.2, 2.5), (0.4, 1.2)),
}
MAX_LIGHTS = 65536


def takes_light_count(scene: Scene) -> bool:
    return scene.name.split("?")[0] in LIGHT_RIGS


def set_light_count(scene: Scene, count: int, seed: int = 1) -> None:
    """Replace the demo's point and spot lights by `count` procedural ones moving on paths
    (in place: the meshes and their GPU copies stay)."""
    from viewer.scene.lightset import ProceduralLights

    base = scene.name.split("?")[0]
    if base not in LIGHT_RIGS:
        raise SceneError("this scene takes no light count", scene.name)
    if not 0 <= count <= MAX_LIGHTS:
        raise SceneError(f"bad light count {count}: expected 0 to {MAX_LIGHTS}", scene.name)
    lo, hi, radius = LIGHT_RIGS[base]
    scene.lights = [l for l in scene.lights if l.type == "directional"]
    scene.light_rig = ProceduralLights.make(count, lo, hi, seed=seed, radius=radius) if count else None
    scene.name = f"{base}?lights={count}"


def _normal(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


# ---------------------------------------------------------------------------------------------
# demo:cornell
# ---------------------------------------------------------------------------------------------


def cornell(options: dict) -> Scene:
    """The Cornell box, 2 m on a side, with its ceiling light as an emissive quad plus a
    point light just below it."""
    b = SceneBuilder("demo:cornell")
    white = b.material("white", base_color=(0.73, 0.71, 0.68, 1.0), roughness=0.9)
    red = b.material("red", base_color=(0.63, 0.065, 0.05, 1.0), roughness=0.9)
    green = b.material("green", base_color=(0.14, 0.45, 0.091, 1.0), roughness=0.9)
    light = b.material("light", base_color=(0.78, 0.78, 0.78, 1.0), emissive=(1.0, 0.85, 0.6), emissive_strength=8.0)
    s = 1.0
    b.add(white, shapes.quad((-s, 0, s), (2 * s, 0, 0), (0, 0, -2 * s), 1, (4, 4)))  # floor
    b.add(white, shapes.quad((-s, 2 * s, -s), (2 * s, 0, 0), (0, 0, 2 * s), 1, (4, 4)))  # ceiling
    b.add(white, shapes.quad((-s, 0, -s), (2 * s, 0, 0), (0, 2 * s, 0), 1, (4, 4)))  # back
    b.add(red, shapes.quad((-s, 0, s), (0, 0, -2 * s), (0, 2 * s, 0), 1, (4, 4)))  # left
    b.add(green, shapes.quad((s, 0, -s), (0, 0, 2 * s), (0, 2 * s, 0), 1, (4, 4)))  # right
    b.add(white, shapes.box((0.6, 1.2, 0.6)), _at(-0.35, 0.6, -0.3, 17))
    b.add(white, shapes.box((0.6, 0.6, 0.6)), _at(0.35, 0.3, 0.3, -17))
    b.add(light, shapes.quad((-0.25, 1.995, -0.25), (0.5, 0, 0), (0, 0, 0.5)))  # faces down
    b.light(type="point", position=(0.0, 1.85, 0.0), color=(1.0, 0.85, 0.6), intensity=2.2, range=4.0, name="ceiling")
    scene = b.build()
    scene.ambient_color, scene.ambient_intensity = (1.0, 1.0, 1.0), 0.08
    scene.camera = Camera(position=(0.0, 1.0, 3.9), target=(0.0, 1.0, 0.0), fov_y=38.0, near=0.05, far=10.0)
    return scene


# ---------------------------------------------------------------------------------------------
# demo:spheres
# ---------------------------------------------------------------------------------------------


def spheres(options: dict) -> Scene:
    """A 5 x 5 grid: metallic rises bottom to top, roughness left to right."""
    b = SceneBuilder("demo:spheres")
    n = 5
    floor = b.material("floor", base_color=(0.18, 0.18, 0.2, 1.0), roughness=0.8)
    b.add(floor, shapes.quad((-4, -2.6, 3), (8, 0, 0), (0, 0, -6), 1, (4, 4)))
    b.add(floor, shapes.quad((-4, -2.6, -2), (8, 0, 0), (0, 6, 0), 1, (4, 4)))
    ball = shapes.sphere(0.4, 40, 20)
    for row in range(n):
        for col in range(n):
            m = b.material(f"m{row}r{col}", base_color=(0.95, 0.64, 0.54, 1.0) if row else (0.8, 0.1, 0.1, 1.0),
                           metallic=row / (n - 1), roughness=max(col / (n - 1), 0.05))
            b.add(m, ball, _at((col - 2) * 1.0, (row - 2) * 1.0, 0.0))
    b.light(type="directional", direction=tuple(_normal((-0.4, -0.6, -1.0))), color=(1.0, 1.0, 1.0), intensity=2.5, name="key")
    b.light(type="point", position=(2.5, 2.2, 2.0), color=(1.0, 0.7, 0.4), intensity=8.0, range=7.0, name="warm")
    b.light(type="point", position=(-2.8, -1.0, 1.8), color=(0.4, 0.6, 1.0), intensity=6.0, range=6.0, name="cool")
    b.light(type="spot", position=(0.0, 0.0, 4.0), direction=(0.0, 0.0, -1.0), color=(1.0, 1.0, 1.0), intensity=10.0, range=9.0,
            inner_cone=np.radians(8), outer_cone=np.radians(14), name="spot")
    scene = b.build()
    scene.ambient_color, scene.ambient_intensity = (0.6, 0.7, 0.9), 0.25
    scene.camera = Camera(position=(0.0, 0.0, 7.5), target=(0.0, 0.0, 0.0), fov_y=45.0, near=0.1, far=30.0)
    if "lights" in options:
        set_light_count(scene, options["lights"])
    return scene


# ---------------------------------------------------------------------------------------------
# demo:instances
# ---------------------------------------------------------------------------------------------

MAX_INSTANCES = 1_000_000


def instances(options: dict) -> Scene:
    """A field of n copies of one small mesh (a 12-triangle box), each its own
    instance as a glTF file with n nodes referencing mesh 0 would make them: what the cost of a
    frame against the node count is measured on. `?n=N`, 20,000 by default."""
    n = options.get("n", 20000)
    if not 1 <= n <= MAX_INSTANCES:
        raise SceneError(f"n = {n}: expected 1 to {MAX_INSTANCES} instances", f"demo:instances?n={n}")
    scene = Scene(name="demo:instances")
    scene.materials = [Material("block", base_color=(0.75, 0.55, 0.35, 1.0), roughness=0.6),
                       Material("ground", base_color=(0.3, 0.32, 0.35, 1.0), roughness=0.9)]
    p, nrm, uv, f = shapes.box((0.5, 0.7, 0.5))
    scene.meshes.append(build_mesh("block", p, f, nrm, uv, material=0))
    side = int(np.ceil(np.sqrt(n)))
    rng = np.random.default_rng(3)
    angles = rng.uniform(0.0, 360.0, n)
    for k in range(n):
        x, z = (k % side - (side - 1) / 2) * 1.0, (k // side - (side - 1) / 2) * 1.0
        scene.instances.append(Instance(0, _at(x, 0.35, z, angles[k]), f"block{k}"))
    half = side / 2 + 1
    gp, gn, guv, gf = shapes.quad((-half, 0, half), (2 * half, 0, 0), (0, 0, -2 * half), 1, (4, 4))
    scene.meshes.append(build_mesh("ground", gp, gf, gn, guv, material=1))
    scene.instances.append(Instance(1, np.eye(4), "ground"))
    scene.lights = [Light(type="directional", direction=tuple(_normal((-0.4, -1.0, -0.3))), intensity=2.5, name="sun")]
    scene.ambient_color, scene.ambient_intensity = (0.6, 0.7, 0.9), 0.3
    d = max(side * 0.75, 4.0)
    scene.camera = Camera(position=(0.0, d * 0.8, d), target=(0.0, 0.0, 0.0), fov_y=50.0, near=d * 0.05, far=d * 4.0)
    return scene


# ---------------------------------------------------------------------------------------------
# demo:interior
# ---------------------------------------------------------------------------------------------


def interior(options: dict) -> Scene:
    """A hall for ambient occlusion where screen space runs out: two rows of columns (columns
    behind columns), a ceiling with beams above the view, and a back room seen through a door."""
    b = SceneBuilder("demo:interior")
    plaster = b.material("plaster", base_color=(0.78, 0.75, 0.7, 1.0), roughness=0.9)
    stone = b.material("stone", base_color=(0.62, 0.6, 0.56, 1.0), roughness=0.8)
    wood = b.material("wood", base_color=(0.45, 0.3, 0.18, 1.0), roughness=0.7)
    x0, x1, z0, z1, h = -8.0, 8.0, -5.0, 5.0, 5.0
    b.add(stone, shapes.quad((x0, 0, z1), (x1 - x0, 0, 0), (0, 0, z0 - z1), 1, (8, 5)))  # floor
    b.add(plaster, shapes.quad((x0, h, z0), (x1 - x0, 0, 0), (0, 0, z1 - z0), 1, (8, 5)))  # ceiling, facing down
    b.add(plaster, shapes.quad((x0, 0, z0), (x1 - x0, 0, 0), (0, h, 0), 1, (8, 2)))  # back wall (-z), facing +z
    b.add(plaster, shapes.quad((x1, 0, z1), (x0 - x1, 0, 0), (0, h, 0), 1, (8, 2)))  # front wall (+z), facing -z
    b.add(plaster, shapes.quad((x0, 0, z1), (0, 0, z0 - z1), (0, h, 0), 1, (5, 2)))  # end wall (-x), facing +x
    b.add(plaster, shapes.quad((x1, 0, z0), (0, 0, z1 - z0), (0, h, 0), 1, (5, 2)))  # end wall (+x), facing -x
    # Two rows of columns: seen from one end of the hall, each hides the ones behind it.
    column = shapes.lathe([(0.32, 0.0), (0.32, 0.2), (0.24, 0.3), (0.22, h - 0.45), (0.3, h - 0.25), (0.38, h - 0.12),
                           (0.38, h)], 20, 0.5)
    for x in np.arange(-6.5, 3.0, 2.0):
        for z in (-2.0, 2.0):
            b.add(stone, column, _at(float(x), 0.0, z))
    for x in np.arange(-7.0, 4.0, 2.0):  # beams under the ceiling, across the hall
        b.add(wood, shapes.box((0.3, 0.4, z1 - z0)), _at(float(x), h - 0.2, 0.0))
    # A partition at x = 4 with a door to the back room (x 4..8).
    t, door_w, door_h = 0.25, 1.4, 2.4
    b.add(plaster, shapes.box((t, h, 4.3)), _at(4.0, h / 2, z0 + 4.3 / 2))
    b.add(plaster, shapes.box((t, h, z1 - (z0 + 4.3 + door_w))), _at(4.0, h / 2, (z1 + z0 + 4.3 + door_w) / 2))
    b.add(plaster, shapes.box((t, h - door_h, door_w)), _at(4.0, door_h + (h - door_h) / 2, z0 + 4.3 + door_w / 2))
    # The back room: a table, a bench against the wall, shelves.
    b.add(wood, shapes.box((1.6, 0.08, 0.9)), _at(6.2, 0.78, 0.0))
    for dx in (-0.7, 0.7):
        for dz in (-0.35, 0.35):
            b.add(wood, shapes.box((0.08, 0.74, 0.08)), _at(6.2 + dx, 0.37, dz))
    b.add(wood, shapes.box((0.5, 0.45, 3.0)), _at(7.7, 0.225, -1.0))
    for y in (1.0, 1.6, 2.2):
        b.add(wood, shapes.box((0.35, 0.05, 2.0)), _at(7.8, y, 2.5))
    # Crates and a low bench in the hall.
    b.add(wood, shapes.box((0.8, 0.8, 0.8)), _at(-5.5, 0.4, -4.3, 15))
    b.add(wood, shapes.box((0.6, 0.6, 0.6)), _at(-4.9, 0.3, -4.4, 40))
    b.add(stone, shapes.box((2.5, 0.45, 0.5)), _at(0.0, 0.225, 4.5))
    b.light(type="point", position=(-3.0, 3.8, 0.0), color=(1.0, 0.8, 0.6), intensity=18.0, range=10.0, name="hall")
    b.light(type="point", position=(6.0, 3.0, 0.0), color=(1.0, 0.85, 0.7), intensity=8.0, range=6.0, name="room")
    scene = b.build()
    scene.ambient_color, scene.ambient_intensity = (0.7, 0.72, 0.78), 0.4
    scene.camera = Camera(position=(-7.4, 1.6, 0.3), target=(4.0, 1.5, 0.8), fov_y=60.0, near=0.05, far=30.0)
    return scene


# ---------------------------------------------------------------------------------------------
# demo:materials
# ---------------------------------------------------------------------------------------------

# Row by row: the feature, its base material, and per column (the first column is the base
# alone) the feature's values: its main parameter and the roughness that goes with it.
MATERIAL_ROWS = (
    ("clearcoat", dict(base_color=(0.7, 0.08, 0.06, 1.0), roughness=0.6),
     [dict(factor=f, roughness=r) for f, r in ((0.25, 0.05), (0.5, 0.05), (1.0, 0.05), (1.0, 0.3), (1.0, 0.6))]),
    ("sheen", dict(base_color=(0.05, 0.08, 0.3, 1.0), roughness=0.8),
     [dict(color=(c, c, c), roughness=r) for c, r in ((0.25, 0.5), (0.5, 0.5), (1.0, 0.5), (1.0, 0.2), (1.0, 0.9))]),
    ("specular", dict(base_color=(0.8, 0.8, 0.8, 1.0), roughness=0.3),
     [dict(factor=0.0), dict(factor=0.5), dict(color=(1.0, 0.5, 0.2)), dict(ior=1.33), dict(ior=2.4)]),
    ("iridescence", dict(base_color=(0.05, 0.05, 0.05, 1.0), roughness=0.2),
     [dict(factor=1.0, thickness_max=t) for t in (200.0, 300.0, 400.0, 600.0, 800.0)]),
    ("anisotropy", dict(base_color=(0.9, 0.9, 0.9, 1.0), metallic=1.0, roughness=0.5),
     [dict(strength=s, rotation=r) for s, r in ((0.25, 0.0), (0.5, 0.0), (0.75, 0.0), (1.0, 0.0), (1.0, np.pi / 2))]),
    ("spec_gloss", dict(base_color=(0.8, 0.5, 0.3, 1.0), roughness=0.4),
     [dict(unlit=True)] + [dict(specular=sp, glossiness=g) for sp, g in
                           (((0.04, 0.04, 0.04), 0.6), ((0.04, 0.04, 0.04), 0.95), ((1.0, 0.77, 0.34), 0.8),
                            ((0.5, 0.3, 0.1), 0.5))]),  # coloured: the diffuse weighted per channel
)


def materials(options: dict) -> Scene:
    """Rows of spheres, one row per material extension, its main parameter sweeping left to right
    beside the base material alone (first column): clearcoat, sheen, specular and ior,
    iridescence, anisotropy, and a row of unlit and specular-glossiness. Lit by the studio
    environment and one key light. The scene of the material tests and the README's picture."""
    from viewer.scene import material_features as mf

    kinds = {"clearcoat": mf.Clearcoat, "sheen": mf.Sheen, "specular": mf.Specular, "iridescence": mf.Iridescence,
             "anisotropy": mf.Anisotropy}
    b = SceneBuilder("demo:materials")
    ball = shapes.sphere(0.42, 48, 24)
    rows = len(MATERIAL_ROWS)
    for r, (feature, base, columns) in enumerate(MATERIAL_ROWS):
        y = (rows - 1) / 2.0 - r
        b.add(b.material(f"{feature} base", **base), ball, _at(-2.5, y, 0.0))
        for c, values in enumerate(columns, start=1):
            kw = dict(base)
            if feature == "spec_gloss" and values.get("unlit"):
                kw["unlit"] = True
            elif feature == "spec_gloss":
                sg = mf.SpecularGlossiness(diffuse=base["base_color"], specular=values["specular"], glossiness=values["glossiness"])
                kw.update(spec_gloss=sg, base_color=sg.diffuse, metallic=0.0, roughness=1.0 - sg.glossiness)
            else:
                kw[feature] = kinds[feature](**values)
            name = "unlit" if kw.get("unlit") else feature
            b.add(b.material(f"{name} {c}", **kw), ball, _at(-2.5 + c, y, 0.0))
    b.light(type="directional", direction=tuple(_normal((-0.5, -0.6, -1.0))), color=(1.0, 0.97, 0.92), intensity=2.0, name="key")
    scene = b.build()
    scene.environment = "studio"
    scene.ambient_intensity = 0.3
    scene.camera = Camera(position=(0.0, 0.0, 8.6), target=(0.0, 0.0, 0.0), fov_y=45.0, near=0.5, far=30.0)
    return scene


DEMOS = {"atrium": atrium, "cornell": cornell, "spheres": spheres, "instances": instances, "interior": interior,
         "materials": materials}
# demo:NAME?key=value options and how each value is parsed.
DEMO_OPTIONS: dict[str, dict] = {"atrium": {"lights": int}, "cornell": {}, "spheres": {"lights": int}, "instances": {"n": int},
                                 "materials": {}}


def load_demo(spec: str) -> Scene:
    """`demo:NAME[?key=value&...]` -> Scene."""
    body = spec[len("demo:"):]
    name, _, query = body.partition("?")
    if name not in DEMOS:
        raise SceneError(f"unknown demo scene (demos: {', '.join('demo:' + d for d in DEMOS)})", spec)
    options = {}
    for key, value in parse_qsl(query, keep_blank_values=True):
        allowed = DEMO_OPTIONS[name]
        if key not in allowed:
            raise SceneError(f"unknown option '{key}' for demo:{name}" + (f" (options: {', '.join(allowed)})" if allowed else " (it takes none)"), spec)
        try:
            options[key] = allowed[key](value)
        except ValueError:
            raise SceneError(f"bad value '{value}' for option '{key}'", spec) from None
    scene = DEMOS[name](options)
    scene.source = None
    return scene
