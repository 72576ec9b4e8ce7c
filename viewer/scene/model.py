"""The scene model: plain data, no GL.

Conventions follow glTF: right-handed, +Y up, metres, linear colour. Matrices are float64
numpy arrays of shape (4, 4) in math order (as numpy.array(glm_matrix) gives them), so that
M @ [x, y, z, 1] transforms a point. Textures keep row 0 as the top row of the image.
"""

from __future__ import annotations

import operator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from viewer.scene import transforms
from viewer.scene.pose import Pose

_matrix_of = operator.attrgetter("matrix")

ALPHA_MODES = ("OPAQUE", "MASK", "BLEND")
LUMENS_PER_WATT = 683.0  # KHR_lights_punctual's candela and lux to the renderer's W/sr and W/m^2
LIGHT_TYPES = ("point", "spot", "directional")


# GL (and glTF) sampler enums.
REPEAT, CLAMP_TO_EDGE, MIRRORED_REPEAT = 10497, 33071, 33648
NEAREST, LINEAR = 9728, 9729
NEAREST_MIPMAP_NEAREST, LINEAR_MIPMAP_NEAREST, NEAREST_MIPMAP_LINEAR, LINEAR_MIPMAP_LINEAR = 9984, 9985, 9986, 9987
WRAP_MODES = (REPEAT, CLAMP_TO_EDGE, MIRRORED_REPEAT)
MAG_FILTERS = (NEAREST, LINEAR)
MIN_FILTERS = (NEAREST, LINEAR, NEAREST_MIPMAP_NEAREST, LINEAR_MIPMAP_NEAREST, NEAREST_MIPMAP_LINEAR, LINEAR_MIPMAP_LINEAR)


@dataclass(frozen=True)
class Sampler:
    """How a texture is sampled (a glTF sampler): wrap modes and filters as GL enums. A filter
    the file leaves open is trilinear (minification) and bilinear (magnification)."""

    wrap_s: int = REPEAT
    wrap_t: int = REPEAT
    min_filter: int = LINEAR_MIPMAP_LINEAR
    mag_filter: int = LINEAR


@dataclass(eq=False)
class Texture:
    """An 8-bit RGBA image and how to sample it. `srgb` is decided by the slot that samples it,
    not here. Two glTF textures over one image with different samplers share `pixels`."""

    name: str
    pixels: np.ndarray  # (H, W, 4) uint8, row 0 = top
    sampler: Sampler = Sampler()

    @property
    def size(self) -> tuple[int, int]:
        return int(self.pixels.shape[1]), int(self.pixels.shape[0])


@dataclass(eq=False)
class Material:
    """glTF metallic-roughness material. Texture channels follow the glTF spec:
    metallic_roughness: G = roughness, B = metallic; occlusion: R."""

    name: str = "default"
    base_color: tuple = (1.0, 1.0, 1.0, 1.0)  # linear RGBA factor
    base_color_texture: Texture | None = None  # sRGB
    metallic: float = 0.0
    roughness: float = 0.5
    metallic_roughness_texture: Texture | None = None  # linear
    normal_texture: Texture | None = None  # linear, tangent space
    normal_scale: float = 1.0
    occlusion_texture: Texture | None = None  # linear
    occlusion_strength: float = 1.0
    emissive: tuple = (0.0, 0.0, 0.0)  # linear RGB factor
    emissive_texture: Texture | None = None  # sRGB
    emissive_strength: float = 1.0  # KHR_materials_emissive_strength
    alpha_mode: str = "OPAQUE"
    alpha_cutoff: float = 0.5
    double_sided: bool = False
    # Per texture slot (SLOTS): which UV set it reads and the 3x3 KHR_texture_transform matrix,
    # both in the mesh's UV convention (v = 0 at the bottom). Absent: set 0, identity.
    uv_sets: dict = field(default_factory=dict)
    uv_transforms: dict = field(default_factory=dict)
    uv_transform_parts: dict = field(default_factory=dict)  # slot -> glTF's (offset, rotation, scale), for animation
    # Material extensions (viewer/scene/material_features.py): None (or False) where unused. Their
    # textures are in `feature_textures` by FEATURE_SLOTS name, with UV sets and transforms above.
    clearcoat: object = None
    sheen: object = None
    specular: object = None  # KHR_materials_specular with KHR_materials_ior
    iridescence: object = None
    anisotropy: object = None
    spec_gloss: object = None  # KHR_materials_pbrSpecularGlossiness
    unlit: bool = False
    transmission: object = None  # KHR_materials_transmission: drawn after the opaque frame, through it
    volume: object = None  # KHR_materials_volume (with KHR_materials_dispersion)
    diffuse_transmission: object = None  # KHR_materials_diffuse_transmission
    feature_textures: dict = field(default_factory=dict)

    SLOTS = ("base_color", "metallic_roughness", "normal", "occlusion", "emissive")

    def features(self) -> tuple[str, ...]:
        """The extensions that change how this material is drawn, by the names of
        material_features.FEATURES; one at its neutral value (a clearcoat of factor 0) is left out."""
        out = [name for name in ("specular", "clearcoat", "sheen", "iridescence", "anisotropy", "spec_gloss", "diffuse_transmission")
               if getattr(self, name) is not None and getattr(self, name).active(self.feature_textures)]
        if self.unlit:
            out.append("unlit")
        if self.transmissive:
            out.append("transmission")
            if self.volume is not None and self.volume.active(self.feature_textures):
                out.append("volume")
        return tuple(out)

    @property
    def transmissive(self) -> bool:
        return self.transmission is not None and self.transmission.active(self.feature_textures)

    @property
    def draw_mode(self) -> str:
        """Where the material is drawn: OPAQUE and MASK in the G-buffer; BLEND, and TRANSMIT (a
        transmissive surface, over the finished opaque frame) in the sorted forward pass."""
        if self.alpha_mode != "BLEND" and self.transmissive:
            return "TRANSMIT"
        return self.alpha_mode

    def uv_set(self, slot: str) -> int:
        return int(self.uv_sets.get(slot, 0))

    def uv_transform(self, slot: str) -> np.ndarray:
        m = self.uv_transforms.get(slot)
        return np.eye(3) if m is None else np.asarray(m, dtype=np.float64)

    @property
    def is_emissive(self) -> bool:
        return max(self.emissive) * self.emissive_strength > 0.0

    def textures(self) -> list[Texture]:
        slots = (
            self.base_color_texture,
            self.metallic_roughness_texture,
            self.normal_texture,
            self.occlusion_texture,
            self.emissive_texture,
        )
        return [t for t in slots if t is not None] + list(self.feature_textures.values())


@dataclass(eq=False)
class Mesh:
    """One triangle list with one material. Vertex arrays are float32; positions are
    local to the mesh (the loader recentres large coordinates into the instance matrix)."""

    name: str
    positions: np.ndarray  # (N, 3) float32
    normals: np.ndarray  # (N, 3) float32, unit length
    uvs: np.ndarray  # (N, 2) float32, v = 0 at the bottom of the image (OpenGL convention)
    tangents: np.ndarray  # (N, 4) float32: xyz unit tangent, w = bitangent sign
    indices: np.ndarray  # (M, 3) uint32
    material: int = 0
    has_uvs: bool = True
    # Optional per-vertex data (None where the file has none):
    uvs1: np.ndarray | None = None  # (N, 2) float32, TEXCOORD_1
    colors: np.ndarray | None = None  # (N, 4) float32 linear RGBA, COLOR_0 (multiplies the base colour)
    joints: np.ndarray | None = None  # (N, 4 S) uint32 joint indices into the skin, S = 1 or 2 sets
    skin_weights: np.ndarray | None = None  # (N, 4 S) float32, each row summing to 1
    morph_deltas: np.ndarray | None = None  # (T, N, 3, 3) float32: per target, position, normal, tangent deltas
    morph_weights: tuple = ()  # the mesh's default weights, one per target
    flat_normals: bool = False  # the file has no normals and the mesh deforms: face normals per frame
    # KHR_materials_variants: the material of each variant (index into Scene.variants) that maps
    # one, and the material drawn where none does; `material` is the one selected now.
    variant_materials: dict = field(default_factory=dict)
    base_material: int | None = None

    @property
    def morph_targets(self) -> int:
        return 0 if self.morph_deltas is None else int(self.morph_deltas.shape[0])

    @property
    def skinned(self) -> bool:
        return self.joints is not None and self.skin_weights is not None

    @property
    def deforms(self) -> bool:
        """Whether its vertices move with the pose (a skin or morph targets)."""
        return self.skinned or self.morph_targets > 0

    @property
    def triangle_count(self) -> int:
        return int(self.indices.shape[0])

    def local_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        # Asked several times a frame (SSAO radius, panel, debug views): scanned once per
        # positions array. Nothing edits positions in place; repairs make new arrays.
        cache = self.__dict__.get("_bounds")
        if cache is None or cache[0] is not self.positions:
            if len(self.positions) == 0:
                lo = hi = np.zeros(3)
            else:
                p = self.positions.astype(np.float64)
                lo, hi = p.min(axis=0), p.max(axis=0)
            lo.flags.writeable = hi.flags.writeable = False
            cache = self.__dict__["_bounds"] = (self.positions, lo, hi)
        return cache[1], cache[2]


@dataclass(eq=False)
class Instance:
    """A mesh placed in the world by a node of the scene graph. An instance under an animated
    glTF node is placed at time t by world(node, t) @ offset; `matrix` is its rest placement."""

    mesh: int
    matrix: np.ndarray  # (4, 4) float64, mesh-local -> world, at rest
    node: str = ""
    gltf_node: int | None = None
    offset: np.ndarray | None = None  # (4, 4) from the glTF node's frame to the mesh
    skin: int | None = None  # index into Scene.skins: its joints place the vertices, not `matrix`
    morph_weights: tuple | None = None  # the node's default morph weights (else the mesh's)
    gltf_mesh: int | None = None  # the file's mesh (its weights may be animated)


@dataclass(eq=False)
class Skin:
    """A glTF skin: the nodes that act as joints and their inverse bind matrices. A joint
    matrix is world(joint) @ inverse_bind; a skinned vertex is the weighted sum of its joints'
    matrices applied to its bind-pose position (the mesh node's own transform is ignored)."""

    joints: tuple  # node indices
    inverse_binds: np.ndarray  # (J, 4, 4) float64
    name: str = ""


@dataclass(eq=False)
class Light:
    """A KHR_lights_punctual light. Intensity is in the spec's units (candela for point and
    spot, lux for directional) and is used directly as the radiometric scale."""

    type: str
    color: tuple = (1.0, 1.0, 1.0)
    intensity: float = 1.0
    position: tuple = (0.0, 0.0, 0.0)  # world, point and spot
    direction: tuple = (0.0, 0.0, -1.0)  # world, the way the light travels (spot, directional)
    range: float = float("inf")  # point and spot: distance where the light reaches exactly zero
    inner_cone: float = 0.0  # radians, spot
    outer_cone: float = np.pi / 4.0  # radians, spot
    name: str = ""
    node: int | None = None  # the glTF node that carries it (it follows that node's animation)
    source: int | None = None  # its index in the file's KHR_lights_punctual lights (animation targets it)


PROJECTIONS = ("perspective", "orthographic")


@dataclass
class Camera:
    """A camera that looks from `position` at `target`: perspective (`fov_y`; `far` may be
    infinite, as a glTF camera without zfar is) or orthographic (`ortho_height` is half the
    height of the view volume, glTF's ymag; the width follows the image's aspect)."""

    position: tuple = (0.0, 0.0, 5.0)
    target: tuple = (0.0, 0.0, 0.0)
    up: tuple = (0.0, 1.0, 0.0)
    fov_y: float = 45.0  # degrees
    near: float = 0.1
    far: float = 100.0
    projection: str = "perspective"
    ortho_height: float = 1.0
    name: str = ""
    # Lens shift: the image centre moves to this NDC point (x right, y up); the window uses it to
    # centre the view in the part of the window that its panel leaves free.
    shift: tuple = (0.0, 0.0)

    @property
    def orthographic(self) -> bool:
        return self.projection == "orthographic"

    def view_matrix(self) -> np.ndarray:
        return transforms.look_at(self.position, self.target, self.up)

    def projection_matrix(self, aspect: float) -> np.ndarray:
        if self.orthographic:
            m = transforms.orthographic(self.ortho_height, aspect, self.near, self.far)
            m[0, 3] += self.shift[0]  # w = 1
            m[1, 3] += self.shift[1]
            return m
        m = transforms.perspective(self.fov_y, aspect, self.near, self.far)
        m[0, 2] -= self.shift[0]  # w = -z
        m[1, 2] -= self.shift[1]
        return m

    def pixels_per_unit(self, height_px: float, view_depth: float) -> float:
        """How many pixels one world unit spans at a view depth, vertically."""
        if self.orthographic:
            return height_px / (2.0 * self.ortho_height)
        return height_px / (2.0 * np.tan(np.radians(self.fov_y) / 2.0) * max(view_depth, 1e-300))

    @property
    def forward(self) -> np.ndarray:
        d = np.asarray(self.target, float) - np.asarray(self.position, float)
        return d / max(np.linalg.norm(d), 1e-300)

    def translated(self, offset) -> "Camera":
        """The same camera moved by `offset` (eye and target together)."""
        from dataclasses import replace

        return replace(self, position=tuple(np.add(self.position, offset)), target=tuple(np.add(self.target, offset)))

    @classmethod
    def framing(
        cls,
        bounds: tuple[np.ndarray, np.ndarray],
        direction=(0.6, 0.45, 1.0),
        fov_y: float = 45.0,
        aspect: float = 16 / 9,
    ) -> "Camera":
        """A camera that sees the whole bounding sphere of `bounds` from `direction`.
        Near and far follow the scene's size, so tiny and huge scenes both work."""
        lo, hi = (np.asarray(b, dtype=np.float64) for b in bounds)
        center = (lo + hi) / 2.0
        radius = max(float(np.linalg.norm(hi - lo)) / 2.0, 1e-9 * max(1.0, float(np.abs(center).max())), 1e-12)
        d = np.asarray(direction, dtype=np.float64)
        d = d / np.linalg.norm(d)
        # Camera basis looking along -d; fit every corner of the box inside the frustum.
        up = np.array([0.0, 1.0, 0.0]) if abs(d[1]) < 0.999 else np.array([0.0, 0.0, -1.0])
        right = np.cross(up, d)
        right /= np.linalg.norm(right)
        true_up = np.cross(d, right)
        tan_y = np.tan(np.radians(fov_y) / 2.0)
        tan_x = tan_y * aspect
        corners = transforms.box_corners(lo, hi) - center
        cx, cy, cz = corners @ right, corners @ true_up, corners @ d
        distance = float(np.max(np.maximum(np.abs(cx) / tan_x, np.abs(cy) / tan_y) + cz)) * 1.08
        distance = max(distance, radius * 1e-3)
        position = center + d * distance
        near = max(distance - radius * 1.5, distance * 1e-3)
        far = distance + radius * 2.0
        return cls(tuple(position), tuple(center), tuple(true_up if abs(d[1]) >= 0.999 else (0.0, 1.0, 0.0)), fov_y, near, far)


def fit_clip_planes(eye, bounds) -> tuple[float, float]:
    """Near and far planes that enclose the box `bounds` seen from `eye`."""
    lo, hi = (np.asarray(b, dtype=np.float64) for b in bounds)
    eye = np.asarray(eye, dtype=np.float64)
    corners = transforms.box_corners(lo, hi)
    far = max(float(np.linalg.norm(corners - eye, axis=1).max()) * 1.05, 1e-6)
    nearest = float(np.linalg.norm(np.clip(eye, lo, hi) - eye))
    return max(nearest * 0.9, far * 1e-4), far


@dataclass(eq=False)
class Scene:
    name: str
    meshes: list[Mesh] = field(default_factory=list)
    materials: list[Material] = field(default_factory=list)
    instances: list[Instance] = field(default_factory=list)
    lights: list[Light] = field(default_factory=list)
    ambient_color: tuple = (1.0, 1.0, 1.0)
    ambient_intensity: float = 0.1
    environment: str = "uniform"  # what lighting.environment = auto lights it with (files: "studio")
    viewer_lights: bool = False  # its lights are the viewer's default rig, not the file's
    camera: Camera | None = None
    source: Path | None = None
    warnings: list[str] = field(default_factory=list)
    repairs: dict = field(default_factory=dict)  # what the loader fixed, for `viewer info`
    node_graph: object | None = None  # viewer.scene.animation.NodeGraph for glTF files
    light_rig: object | None = None  # viewer.scene.lightset.ProceduralLights, for many-light demos
    skins: list[Skin] = field(default_factory=list)
    cameras: list = field(default_factory=list)  # viewer.scene.cameras.FileCamera, in file order
    animations: list = field(default_factory=list)  # viewer.scene.animation.AnimationInfo, for `viewer info`
    extensions: dict = field(default_factory=dict)  # glTF extensionsUsed -> "supported" or "ignored"
    decode_seconds: dict = field(default_factory=dict)  # codec -> seconds spent decoding at load (viewer info)
    metadata: dict = field(default_factory=dict)  # title, creator, licence, copyright, generator (viewer info)
    variants: list = field(default_factory=list)  # KHR_materials_variants names, in file order
    variant: int | None = None  # the one selected (None: every mesh's own material)

    def select_variant(self, which) -> None:
        """Draw the material variant `which` (a name or an index; None: the file's own materials)."""
        from viewer.errors import SceneError

        if which is None:
            index = None
        elif isinstance(which, int) and not isinstance(which, bool) and 0 <= which < len(self.variants):
            index = which
        elif which in self.variants:
            index = self.variants.index(which)
        else:
            listed = ", ".join(repr(v) for v in self.variants) or "none"
            raise SceneError(f"has no material variant {which!r} (its variants: {listed})", self.name)
        for mesh in self.meshes:
            if mesh.base_material is None:
                mesh.base_material = mesh.material
            mesh.material = mesh.variant_materials.get(index, mesh.base_material)
        self.variant = index

    # ---- the scene at time t ---------------------------------------------------------------
    @property
    def animated(self) -> bool:
        """Whether anything changes with time: animated nodes or properties (materials, lights,
        cameras, visibility), or a procedural light rig."""
        return bool(self.light_rig is not None or (self.node_graph is not None and self.node_graph.animated))

    def _properties(self, kind: str) -> list:
        g = self.node_graph
        return [c for c in g.properties if c.target.kind == kind] if g is not None and g.properties else []

    @property
    def geometry_animated(self) -> bool:
        """Whether any mesh instance moves, deforms, appears or disappears (moving lights and
        changing materials alone leave every pixel in place)."""
        g = self.node_graph
        if g is None or not g.animated:
            return False
        if self._properties("visible"):
            return True
        moving = g.moving_nodes()
        return any(i.gltf_node in moving for i in self.instances if i.gltf_node is not None and i.skin is None) \
            or self.deforming

    def _world(self, t: float):
        """World matrices of the node graph at t; a frame asks for them for instances, punctual
        and directional lights at the same t, so the last answer is kept. None: no node moves."""
        g = self.node_graph
        if g is None or not g.channels:
            return None
        cache = self.__dict__.get("_world_at")
        if cache is None or cache[0] is not g or cache[1] != t:
            cache = self.__dict__["_world_at"] = (g, t, g.world(t))
        return cache[2]

    def pose(self, t: float = 0.0) -> Pose:
        """The scene at time t as a frame draws it (viewer/scene/pose.py): instance matrices, the
        joint matrices of every skin, the morph weights of every morphed instance, the instances
        hidden (KHR_node_visibility) and the materials, where animation changes them."""
        world = self._world(t)
        if world is None:
            matrices = self._rest_matrices()
        else:
            matrices = tuple(world[i.gltf_node] @ i.offset if i.gltf_node is not None and i.offset is not None
                             else i.matrix for i in self.instances)
        return Pose(float(t), matrices, self._joints(world), self._weights(t), self.hidden_instances(t),
                    self.materials_at(t))

    def materials_over_clip(self, indices) -> list:
        """Materials `indices` as the whole clip shows them: each as the file has it, and each
        animated one at every key (and between keys; property_animation.key_times). What the frame
        plan bounds from materials (emission, the brightest albedo, the smoothest surface) holds
        at every time then (for cubic splines, to the sampling's accuracy)."""
        out = [self.materials[k] for k in indices]
        channels = self._properties("material")
        if channels:
            from viewer.scene.property_animation import key_times

            for t in key_times(channels):
                at = self.materials_at(t)
                out.extend(at[k] for k in indices)
        return out

    def lights_over_clip(self) -> list:
        """The scene's lights as the whole clip shows them, for bounds: each animated light at
        every key (and between keys) besides its rest value; hidden or not."""
        channels = self._properties("light")
        if not channels:
            return self.lights
        from viewer.scene.property_animation import key_times, light_at

        out = list(self.lights)
        for t in key_times(channels):
            for light in self.lights:
                mine = [c for c in channels if c.target.index == light.source]
                if mine:
                    out.append(light_at(light, mine, t, LUMENS_PER_WATT))
        return out

    def hidden_nodes(self, t: float = 0.0) -> frozenset:
        g = self.node_graph
        if g is None or not (g.visible or self._properties("visible")):
            return frozenset()
        from viewer.scene.property_animation import hidden_nodes

        return hidden_nodes(g.parents, g.visible, self._properties("visible"), t)

    def hidden_instances(self, t: float = 0.0) -> frozenset:
        """Instances whose node is hidden at t (KHR_node_visibility)."""
        nodes = self.hidden_nodes(t)
        if not nodes:
            return frozenset()
        return frozenset(k for k, i in enumerate(self.instances) if i.gltf_node in nodes)

    def materials_at(self, t: float = 0.0) -> tuple | None:
        """The materials at t where animation changes any (KHR_animation_pointer), else None:
        the scene's own are drawn."""
        channels = self._properties("material") + self._properties("texture_transform")
        if not channels:
            return None
        from viewer.scene.property_animation import material_at

        by_material: dict[int, list] = {}
        for c in channels:
            by_material.setdefault(c.target.index, []).append(c)
        return tuple(material_at(m, by_material[k], t) if k in by_material else m for k, m in enumerate(self.materials))

    def _joints(self, world) -> dict:
        if not self.skins:
            return {}
        if world is None:  # at rest: the same arrays every frame
            cache = self.__dict__.get("_rest_joints")
            if cache is None or cache[0] is not self.skins:
                rest = self.node_graph.world_rest()
                cache = self.__dict__["_rest_joints"] = (self.skins, {s: np.stack([rest[j] for j in skin.joints]) @ skin.inverse_binds
                                                                      for s, skin in enumerate(self.skins)})
            return cache[1]
        return {s: np.stack([world[j] for j in skin.joints]) @ skin.inverse_binds for s, skin in enumerate(self.skins)}

    def _rest_matrices(self) -> tuple:
        """The instances' own matrices, one tuple object for as long as they are the same arrays:
        a static scene's poses share it, so that what is derived from it (the renderer's
        placements and instance tables) is recognised by identity. Gathering and comparing the
        matrices runs in C (about 0.5 ms for 20,000); a matrix assigned anew is a new tuple."""
        current = tuple(map(_matrix_of, self.instances))
        cached = self.__dict__.get("_rest_matrices_of")
        if cached is None or len(cached) != len(current) or not all(map(operator.is_, cached, current)):
            cached = self.__dict__["_rest_matrices_of"] = current
        return cached

    def _morphed_instances(self) -> list[int]:
        key = (tuple(self.instances), tuple(self.meshes))
        cache = self.__dict__.get("_morphed_of")
        if cache is None or cache[0] != key:
            cache = self.__dict__["_morphed_of"] = (key, [k for k, i in enumerate(self.instances)
                                                           if self.meshes[i.mesh].morph_targets])
        return cache[1]

    def _weights(self, t: float) -> dict:
        """Per morphed instance: its node's animated weights, else its node's own, else its mesh's
        (animated by KHR_animation_pointer, or as the file has them)."""
        g = self.node_graph
        mesh_channels = {c.target.index: c for c in self._properties("mesh_weights")}
        out = {}
        for k in self._morphed_instances():
            inst = self.instances[k]
            mesh = self.meshes[inst.mesh]
            animated = g.weights(inst.gltf_node, t) if g is not None and inst.gltf_node is not None and g.channels else None
            if animated is not None:
                w = animated
            elif inst.morph_weights is not None:
                w = inst.morph_weights
            elif inst.gltf_mesh in mesh_channels:
                w = mesh_channels[inst.gltf_mesh].at(t)
            else:
                w = mesh.morph_weights
            w = np.asarray(w, dtype=np.float64)[: mesh.morph_targets]
            out[k] = np.pad(w, (0, mesh.morph_targets - len(w)))
        return out

    @property
    def deforming(self) -> bool:
        """Whether any vertex moves with time: an animated joint of a skin in use, or animated
        morph weights of a drawn morphed mesh."""
        g = self.node_graph
        if g is None or not g.animated:
            return False
        moving, morphing = g.moving_nodes(), g.morphing_nodes()
        skins = {i.skin for i in self.instances if i.skin is not None}
        if any(j in moving for s in skins for j in self.skins[s].joints):
            return True
        meshes = {c.target.index for c in self._properties("mesh_weights")}
        return any(self.meshes[i.mesh].morph_targets and (i.gltf_node in morphing or (i.gltf_mesh in meshes and i.morph_weights is None))
                   for i in self.instances)

    def lights_at(self, t: float = 0.0) -> list["Light"]:
        """The scene's own lights (not the procedural rig) at t: moved by their nodes' animation,
        changed by KHR_animation_pointer, and without those of hidden nodes. A scene where none of
        that happens gives its own list, the same object every time (consumers cache by it)."""
        world = self._world(t)
        channels = self._properties("light")
        hidden = self.hidden_nodes(t)
        placed = world is not None and any(l.node is not None for l in self.lights)
        if not (placed or channels or hidden):
            return self.lights
        from dataclasses import replace

        from viewer.scene.property_animation import light_at

        out = []
        for light in self.lights:
            if light.node is not None and light.node in hidden:
                continue
            if placed and light.node is not None:
                pos, direction = transforms.placement(world[light.node])
                light = replace(light, position=tuple(pos), direction=tuple(direction))
            mine = [c for c in channels if c.target.index == light.source]
            if mine:
                light = light_at(light, mine, t, LUMENS_PER_WATT)
            out.append(light)
        return out

    def punctual_parts(self, t: float = 0.0) -> list:
        """The point and spot lights at time t as viewer.scene.lightset.LightColumns, one block
        for the scene's own lights and one for the procedural rig. A block's constant columns
        (colour, range, cones) are the same arrays every frame, so that consumers can cache."""
        from viewer.scene.lightset import LightColumns

        lights = self.lights_at(t)
        # Static lights: built once, not every frame. The cache holds the list itself and compares
        # by identity: lights moved by animation come as a new list each frame, and a key made of
        # id() would match a freed list whose address Python has handed to the next one.
        cache = self.__dict__.get("_columns")
        if cache is None or cache[0] is not lights or cache[1] != len(lights):
            cache = self.__dict__["_columns"] = (lights, len(lights), LightColumns.from_lights(lights))
        return [cache[2]] + ([self.light_rig.at(t)] if self.light_rig is not None else [])

    def punctual_at(self, t: float = 0.0):
        """Every point and spot light at time t as one viewer.scene.lightset.LightColumns."""
        from viewer.scene.lightset import LightColumns

        return LightColumns.concat(self.punctual_parts(t))

    def directional_at(self, t: float = 0.0) -> list["Light"]:
        return [l for l in self.lights_at(t) if l.type == "directional"]

    # ---- queries used by the frame plan and the CLI ----------------------------------------
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """World-space axis-aligned bounds of all instances at rest (zeros for an empty scene).
        Asked several times a frame (AO radius, debug views, the panel): computed once per set of
        instances and meshes, all instances at once."""
        key = (tuple(self.instances), tuple(self.meshes))
        cache = self.__dict__.get("_bounds_at")
        if cache is None or cache[0] != key:
            cache = self.__dict__["_bounds_at"] = (key, self._compute_bounds())
        return cache[1]

    def _compute_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        if any(self.meshes[i.mesh].deforms for i in self.instances):  # its joints and weights place it
            return self.pose_bounds(self.pose(0.0))
        hidden = self.hidden_instances(0.0)  # KHR_node_visibility: what is not drawn is not framed
        placed = [i for k, i in enumerate(self.instances) if len(self.meshes[i.mesh].positions) and k not in hidden]
        if not placed:
            z = np.zeros(3)
            return z, z
        world = self.rest_corners(placed)
        lo, hi = world.min(axis=1), world.max(axis=1)
        return lo.min(axis=0), hi.max(axis=0)

    def rest_corners(self, instances) -> np.ndarray:
        """(K, 8, 3) world-space corners of each instance's mesh bounds, placed at rest."""
        local = np.array([self.meshes[i.mesh].local_bounds() for i in instances])  # (K, 2, 3)
        idx = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)])  # corner -> lo/hi per axis
        corners = np.concatenate([local[:, idx, np.arange(3)], np.ones((len(instances), 8, 1))], axis=2)  # (K, 8, 4)
        return np.matmul(corners, np.array([i.matrix for i in instances]).transpose(0, 2, 1))[..., :3]

    @property
    def radius(self) -> float:
        lo, hi = self.bounds()
        return float(np.linalg.norm(hi - lo)) / 2.0

    @property
    def triangle_count(self) -> int:
        key = (tuple(self.instances), tuple(self.meshes))
        cache = self.__dict__.get("_triangles")
        if cache is None or cache[0] != key:  # asked every frame by the plan: counted once
            cache = self.__dict__["_triangles"] = (key, sum(self.meshes[i.mesh].triangle_count for i in self.instances))
        return cache[1]

    def lights_of(self, *types: str) -> list[Light]:
        return [light for light in self.lights if light.type in types]

    def default_camera(self, aspect: float = 16 / 9, t: float = 0.0) -> Camera:
        """The scene's own view (a demo's), else a camera that frames everything the animation ever
        reaches, as every peer viewer opens a file. A file's cameras are authored shots, picked by
        `file_camera` (`--camera N`, the panel's list)."""
        if self.camera is not None:
            return self.camera
        return Camera.framing(self.clip_bounds(), aspect=aspect)

    def file_camera(self, index: int, t: float = 0.0, aspect: float | None = None) -> Camera:
        """The file's camera `index` where its node is at time t; its target (the window's orbit
        pivot) is the point ahead nearest the centre of the scene. With the picture's `aspect`, a
        camera that says its own (perspective aspectRatio, orthographic xmag / ymag) keeps its
        shot whole: where the picture is narrower than the shot, the view widens vertically until
        the shot's full width fits (the Khronos Sample Viewer letterboxes instead); where it is
        wider, the shot's full height is kept and more is seen on the sides."""
        from dataclasses import replace

        cam = self.cameras[index]
        channels = [c for c in self._properties("camera") if c.target.index == cam.index]
        if channels:
            from viewer.scene.property_animation import camera_at

            cam = camera_at(cam, channels, t)
        world = self._world(t)
        m = world[cam.node] if world is not None else self.node_graph.world_rest()[cam.node]
        lo, hi = self.clip_bounds()
        centre = (np.asarray(lo) + np.asarray(hi)) / 2.0
        forward = -np.asarray(m[:3, 2], dtype=np.float64)
        forward /= max(float(np.linalg.norm(forward)), 1e-300)
        focus = float(np.dot(centre - m[:3, 3], forward))
        if not focus > cam.near:
            focus = max(float(np.linalg.norm(hi - lo)) / 2.0, cam.near * 10.0, 1e-6)
        placed = cam.at(m, focus)
        if aspect is None or cam.aspect is None or not aspect < cam.aspect:
            return placed
        widen = cam.aspect / aspect
        if placed.orthographic:
            return replace(placed, ortho_height=placed.ortho_height * widen)
        half = np.arctan(np.tan(np.radians(placed.fov_y) / 2.0) * widen)
        return replace(placed, fov_y=float(min(np.degrees(2.0 * half), 170.0)))

    CLIP_SAMPLES = 48  # times at which an animated scene's bounds are taken for framing

    def clip_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """World bounds of every instance over the whole animation clip (sampled; the rest bounds
        for a still scene), so that a framing camera keeps a moving model in the picture."""
        g = self.node_graph
        if g is None or not g.animated or not self.instances:
            return self.bounds()
        key = (tuple(self.instances), tuple(self.meshes), g.channels, len(g.channels))
        cache = self.__dict__.get("_clip_bounds")
        if cache is None or cache[0] != key:
            lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
            for time in np.linspace(0.0, g.duration, self.CLIP_SAMPLES):
                plo, phi = self.pose_bounds(self.pose(float(time)))
                lo, hi = np.minimum(lo, plo), np.maximum(hi, phi)
            cache = self.__dict__["_clip_bounds"] = (key, (lo, hi))
        return cache[1]

    def pose_bounds(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        """World bounds of the instances in a pose (deformed meshes vertex by vertex)."""
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        for k, inst in enumerate(self.instances):
            mesh = self.meshes[inst.mesh]
            if not len(mesh.positions) or k in pose.hidden:
                continue
            if mesh.deforms:
                p = pose.world_positions(self, k)
            else:
                a, b = mesh.local_bounds()
                corners = np.array([[x, y, z] for x in (a[0], b[0]) for y in (a[1], b[1]) for z in (a[2], b[2])])
                m = np.asarray(pose.matrices[k], dtype=np.float64)
                p = corners @ m[:3, :3].T + m[:3, 3]
            lo, hi = np.minimum(lo, p.min(axis=0)), np.maximum(hi, p.max(axis=0))
        if not np.all(np.isfinite(lo)):
            return np.zeros(3), np.zeros(3)
        return lo, hi

    def textures(self) -> list[Texture]:
        seen: dict[int, Texture] = {}
        for m in self.materials:
            for t in m.textures():
                seen.setdefault(id(t), t)
        return list(seen.values())
