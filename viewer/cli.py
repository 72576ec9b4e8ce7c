"""`viewer view | render | plan | info | bench`.

Every user error becomes one line `viewer: error: ...` on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
import warnings
from pathlib import Path

import numpy as np

from viewer.errors import ViewerError

DEFAULT_SCENE = "demo:atrium"


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line and exit code 2."""

    def error(self, message: str):
        raise ViewerError(f"{self.prog}: {message} (see --help)")


def parse_size(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text or "")
    if not m:
        raise ViewerError(f"bad size '{text}': expected WxH, e.g. 1280x720")
    from viewer.render.renderer import check_size

    return check_size((int(m.group(1)), int(m.group(2))))


def positive_int(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return n


def parse_vec3(text: str, what: str) -> tuple[float, float, float]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 3 or not all(np.isfinite(values)):
        raise ViewerError(f"bad {what} '{text}': expected three numbers X,Y,Z")
    return values


STATS_FRAMES = 5
COMMANDS = ("view", "render", "plan", "info", "bench")
VECTOR_OPTIONS = ("--look-from", "--look-at")
_NUMBERS = re.compile(r"^-[\d.]+(e[-+]?\d+)?(,[-+]?[\d.]+(e[-+]?\d+)?)*$", re.IGNORECASE)


def join_negative_vectors(argv: list[str]) -> list[str]:
    """`--look-from -3,2,5` as people type it: argparse would take "-3,2,5" for an option."""
    out, i = [], 0
    while i < len(argv):
        if argv[i] in VECTOR_OPTIONS and i + 1 < len(argv) and _NUMBERS.match(argv[i + 1]):
            out.append(f"{argv[i]}={argv[i + 1]}")
            i += 2
            continue
        out.append(argv[i])
        i += 1
    return out


def _quiet_stdout() -> None:
    """After a closed pipe (`viewer plan | head -1`): send what is left of stdout nowhere, so that
    the interpreter's last flush does not raise again."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())


SOFTWARE_TEXTURE_BYTES = 3 * 2**29  # 1.5 GiB: llvmpipe's framebuffers are incomplete beyond (10000^2 RGBA32F works, 10300^2 not)


def available_memory() -> int | None:
    """Bytes the system can still give (MemAvailable), or None where it cannot say."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def check_fits(ctx, scene, settings, size) -> None:
    """Refuse, before any allocation, a size the GL cannot hold or whose targets the memory cannot."""
    from viewer.render.graph.pipeline import plan

    limit = min(int(ctx.info.get("GL_MAX_TEXTURE_SIZE", 16384)), int(ctx.info.get("GL_MAX_RENDERBUFFER_SIZE", 16384)))
    if max(size) > limit:
        raise ViewerError(f"--size {size[0]}x{size[1]}: this GL's textures are at most {limit} px a side")
    from viewer.render.gpu.context import is_software

    frame_plan = plan(scene, settings, size, software=is_software(ctx))
    name, desc = max(frame_plan.targets.items(), key=lambda kv: kv[1].bytes_at(size, size), default=(None, None))
    largest = desc.bytes_at(size, size) if desc is not None else 0
    if is_software(ctx) and largest > SOFTWARE_TEXTURE_BYTES:  # llvmpipe refuses larger textures (measured)
        raise ViewerError(f"--size {size[0]}x{size[1]}: the {name} target needs {largest / 2**30:.1f} GiB, more than "
                          f"the {SOFTWARE_TEXTURE_BYTES / 2**30:.1f} GiB one texture may have on software GL")
    need = frame_plan.total_bytes
    free = available_memory()
    if free is not None and need > 0.8 * free:
        raise ViewerError(f"--size {size[0]}x{size[1]}: the frame's targets need {need / 2**30:.1f} GiB, "
                          f"more than the {free / 2**30:.1f} GiB of memory available")


def build_settings(args, base=None):
    """--settings FILE (or `base`, or the defaults), then --set and --view on top."""
    from viewer.render.settings import Settings, apply_override, set_value

    if getattr(args, "settings", None):
        settings = Settings.load(args.settings)
    else:
        settings = base if base is not None else Settings()
    for text in getattr(args, "set", None) or []:
        apply_override(settings, text)
    if getattr(args, "view", None) is not None:  # --view "" is a bad view, not no view
        set_value(settings, "render.view", args.view, "--view")
    return settings


def build_camera(args, scene, size):
    """The scene's camera, or one from --look-from/--look-at/--fov with near/far fitted to the scene."""
    from viewer.scene.model import Camera, fit_clip_planes

    time = float(getattr(args, "time", 0.0) or 0.0)
    index = getattr(args, "camera", None)
    if index is not None:
        if not scene.cameras:
            raise ViewerError(f"--camera {index}: {scene.name} has no cameras")
        if not 0 <= index < len(scene.cameras):
            raise ViewerError(f"--camera {index}: {scene.name} has {len(scene.cameras)} camera"
                              f"{'s' if len(scene.cameras) > 1 else ''} (0..{len(scene.cameras) - 1})")
        base = scene.file_camera(index, time, size[0] / size[1])
    else:
        base = scene.default_camera(size[0] / size[1], time)
    look_from, look_at, fov = (getattr(args, k, None) for k in ("look_from", "look_at", "fov"))
    if not (look_from or look_at or fov is not None):
        return base
    eye = parse_vec3(look_from, "--look-from") if look_from else tuple(base.position)
    target = parse_vec3(look_at, "--look-at") if look_at else tuple(base.target)
    if np.allclose(eye, target):
        raise ViewerError("--look-from and --look-at are the same point")
    fov = float(fov) if fov is not None else base.fov_y
    if not 0.1 <= fov <= 170.0:
        raise ViewerError(f"bad --fov {fov:g}: expected degrees in [0.1, 170]")
    near, far = fit_clip_planes(eye, scene.bounds())
    return Camera(eye, target, (0.0, 1.0, 0.0), fov, near, far)


# ---- commands ---------------------------------------------------------------------------


def cmd_render(args) -> int:
    from viewer.render.gpu.context import create_headless_context, release_context
    from viewer.render.gpu.export import write_gbuffer
    from viewer.render.renderer import Renderer
    from viewer.scene import load_scene

    size = parse_size(args.size)
    settings = build_settings(args)
    if args.stats:
        settings.profile.fence = True  # time each pass on its own
    elif args.stats_frames != STATS_FRAMES:
        print("viewer: warning: --stats-frames has no effect without --stats", file=sys.stderr)
    out = Path(args.output)
    if out.suffix.lower() != ".png":
        raise ViewerError("the output must be a .png file", str(out))
    check_shutter(args.shutter, args.time)
    scene = load_scene(args.scene)
    print_warnings(scene)
    select_variant(scene, args)
    camera = build_camera(args, scene, size)
    inputs = reference_inputs(scene, camera, size, settings, args.ref_samples)
    ctx = create_headless_context()
    try:
        check_fits(ctx, scene, settings, size)
    except ViewerError:
        release_context(ctx)
        raise
    renderer = Renderer(ctx, size)
    try:
        frame = renderer.render(scene, camera, settings, time=args.time, inputs=inputs, shutter=args.shutter)
        if args.accumulate:
            settings.render.refine_frames = max(settings.render.refine_frames, args.accumulate)
            for _ in range(args.accumulate):
                frame = renderer.render(scene, camera, settings, time=args.time, inputs=inputs, refine=True)
        from PIL import Image

        from viewer.render.legend import annotate, legend_for

        legend = legend_for(frame)  # a debug view's scale, tile names, or why it is empty
        if legend is not None and legend.empty:
            print(f"viewer: warning: view {settings.render.view}: {legend.empty}", file=sys.stderr)
        try:
            out.parent.mkdir(parents=True, exist_ok=True)  # one rule for -o, --screenshot and --gbuffer-out
            Image.fromarray(annotate(frame.image(), legend)).save(out)
        except OSError as exc:
            raise ViewerError(f"cannot write the image ({exc.strerror})", str(out)) from None
        print(f"wrote {out} ({size[0]}x{size[1]}, view {settings.render.view})")
        if args.stats:
            from viewer.bench.common import timed_frames

            # The first frame pays for shader compilation and first-use uploads; time warm ones.
            timed = timed_frames(renderer, scene, camera, settings, args.stats_frames, warmup=0,
                                 time=args.time, inputs=inputs, shutter=args.shutter)
            print_stats(renderer, frame, settings, timed)
        if args.gbuffer_out:
            gframe = frame
            ao = frame.plan.resolve("ao")  # the AO lighting uses, where AO runs
            if not frame.plan.step("gbuffer").runs or (ao is not None and ao not in frame.plan.targets):
                # Render the G-buffer (and the AO lighting uses) on their own, same camera and time.
                from viewer.render.graph.pipeline import plan
                from viewer.render.graph.views import view_showing

                gsettings = settings.copy()
                gsettings.lighting.technique = "volumes"
                gsettings.render.view = "albedo"
                ao = plan(scene, gsettings, size, software=renderer.software).resolve("ao")
                if ao is not None:
                    gsettings.render.view = view_showing(ao)
                gframe = renderer.render(scene, camera, gsettings, time=args.time)
            files = write_gbuffer(gframe, args.gbuffer_out)
            print(f"wrote {len(files)} files to {args.gbuffer_out}")
    finally:
        renderer.release()
        release_context(ctx)
    return 0


def select_variant(scene, args) -> None:
    if getattr(args, "variant", None) is not None:
        scene.select_variant(args.variant)


def print_warnings(scene) -> None:
    from viewer.errors import warning_lines

    for line in warning_lines(scene.name, scene.warnings):
        print(line, file=sys.stderr)


def reference_inputs(scene, camera, size, settings, samples: int) -> dict:
    """The ray-traced AO for the views that show it (the renderer takes it as an input)."""
    from viewer.render.lighting.ao_params import ssao_radius
    from viewer.render.graph.views import views_needing

    if settings.render.view not in views_needing("ao_reference"):
        return {}
    from viewer.reference.ao import reference_ao

    ref = reference_ao(scene, camera, size, ssao_radius(scene, settings), samples)
    return {"ao_reference": ref.ao}


def print_stats(renderer, frame, settings, timed: list) -> None:
    from viewer.bench.common import median_of
    from viewer.render import gbuffer

    print(f"timing: {renderer.timer.label}, median of {len(timed)} frames after the first")
    for name in frame.timings:
        print(f"  {name:<18} {median_of(timed, (name,)):8.2f} ms")
    print(f"  {'total':<18} {median_of(timed):8.2f} ms")
    print(f"  {'first frame':<18} {frame.total_ms:8.2f} ms")
    w, h = frame.size
    print(f"G-buffer at {w}x{h}:")
    live, traits = frame.plan.live, frame.plan.traits
    for row in gbuffer.layout_table(settings, frame.size, live, traits):
        print(f"  {row['target']:<10} {row['format']:<8} {row['bytes_per_pixel']:2d} B/px  {row['bytes'] / 2**20:8.2f} MiB  {row['channels']}")
    total = renderer.gbuffer_bytes(settings, live, traits)
    print(f"  {'total':<10} {'':<8} {gbuffer.bytes_per_pixel(settings, live, traits):2d} B/px  {total / 2**20:8.2f} MiB")
    print(f"all targets of this frame's plan: {frame.plan.total_bytes / 2**20:.2f} MiB")
    print("stats: " + ", ".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}" for k, v in frame.stats.items()))


def cmd_view(args) -> int:
    from viewer.app.settings_store import SettingsStore
    from viewer.app.window import ViewerApp
    if args.screenshot and Path(args.screenshot).suffix.lower() != ".png":
        raise ViewerError("the screenshot must be a .png file", args.screenshot)
    if args.screenshot and args.frames is None:
        args.frames = 1  # save after the first frame and exit, rather than run until closed
    scripted = args.frames is not None
    store = SettingsStore()
    # Scripted runs start from defaults so that their pictures do not depend on the user's file.
    settings = build_settings(args, None if (scripted or args.settings) else store.load())
    app = ViewerApp(args.scene, settings, parse_size(args.size), args.window, store=store, scripted=scripted,
                    orbit_seconds=args.orbit_seconds, camera=args.camera, variant=args.variant)
    try:
        app.run(frames=args.frames, screenshot=args.screenshot, log=args.log)
    finally:
        app.close()
    return 0


def cmd_info(args) -> int:
    from viewer.scene import load_scene

    scene = load_scene(args.scene)
    lo, hi = scene.bounds()
    used = {scene.meshes[i.mesh].material for i in scene.instances}
    print(f"scene: {scene.name}")
    for key in ("title", "creator", "licence", "copyright", "generator"):
        if key in scene.metadata:
            print(f"{key}: {scene.metadata[key]}")
    print(f"meshes: {len(scene.meshes)}  instances: {len(scene.instances)}  triangles: {scene.triangle_count}")
    print(f"materials: {len(scene.materials)} ({len(used)} used)")
    for i, m in enumerate(scene.materials):
        tex = [n for n, t in (("base", m.base_color_texture), ("mr", m.metallic_roughness_texture), ("normal", m.normal_texture),
                              ("occlusion", m.occlusion_texture), ("emissive", m.emissive_texture)) if t is not None]
        tex += sorted(m.feature_textures)
        features = m.features()
        print(f"  [{i}] {m.name}: base {tuple(round(c, 3) for c in m.base_color)} metallic {m.metallic:g} roughness {m.roughness:g}"
              f" alpha {m.alpha_mode}{' double-sided' if m.double_sided else ''}{' emissive' if m.is_emissive else ''}"
              + (f" features: {', '.join(features)}" if features else "")
              + (f" textures: {', '.join(tex)}" if tex else ""))
    textures = scene.textures()
    print(f"textures: {len(textures)}" + "".join(f"\n  {t.name}: {t.size[0]}x{t.size[1]}" for t in textures))
    print(f"environment: {scene.environment} (what lighting.environment = auto lights it with)")
    rig = " (the viewer's key and fill: the file has no lights)" if scene.viewer_lights else ""
    print(f"lights: {len(scene.lights)}{rig}")
    from viewer.render.lighting.lights import RANGE_CUTOFF, effective_range

    for light in scene.lights:
        extra = f" range {light.range:g}" if light.type != "directional" else ""
        if light.type != "directional" and not np.isfinite(light.range):
            cut = float(effective_range(np.array([max(light.color) * light.intensity]), np.array([np.inf]))[0])
            extra = (f" range unbounded: its volume is cut off at {cut:.4g} (where intensity / d^2 falls to "
                     f"{RANGE_CUTOFF:g}, at render.intensity_scale 1)")
        print(f"  {light.type} '{light.name}': intensity {light.intensity:g} colour {tuple(round(c, 3) for c in light.color)}{extra}")
    print(f"bounds: min {tuple(round(float(v), 6) for v in lo)} max {tuple(round(float(v), 6) for v in hi)}")
    if scene.skins or any(m.morph_targets for m in scene.meshes):
        morphed = [m for m in scene.meshes if m.morph_targets]
        print(f"skins: {len(scene.skins)}" + "".join(f"\n  {s.name}: {len(s.joints)} joints" for s in scene.skins)
              + f"\nmorphed meshes: {len(morphed)}" + "".join(f"\n  {m.name}: {m.morph_targets} targets" for m in morphed))
    print(f"cameras: {len(scene.cameras)}" + "".join(f"\n  [{i}] {c.name}: {c.describe()}" for i, c in enumerate(scene.cameras)))
    if scene.animations:
        print(f"animations: {len(scene.animations)}")
        for a in scene.animations:
            drives = [f"{a.nodes} node{'s' if a.nodes != 1 else ''}" + (f" ({a.joints} joints)" if a.joints else "")]
            if a.weights:
                drives.append(f"morph weights of {a.weights} node{'s' if a.weights != 1 else ''}")
            if a.properties:
                drives.append(f"{a.properties} other propert{'ies' if a.properties != 1 else 'y'} (KHR_animation_pointer)")
            print(f"  {a.name}: {a.duration:.3g} s, {a.channels} channels, drives {', '.join(drives)}"
                  + (" (playing)" if a.playing else ""))
    if scene.extensions:
        print("extensions used: " + ", ".join(f"{e} ({state})" for e, state in scene.extensions.items()))
    if scene.variants:
        print(f"material variants: {len(scene.variants)}" + "".join(
            f"\n  [{i}] {name}: {sum(i in m.variant_materials for m in scene.meshes)} primitives" for i, name in enumerate(scene.variants)))
    if scene.decode_seconds:
        print("decoded at load: " + ", ".join(f"{codec} {seconds * 1e3:.1f} ms"
                                               for codec, seconds in sorted(scene.decode_seconds.items())))
    if scene.repairs:
        print("repaired at load: " + ", ".join(f"{k}: {v}" for k, v in scene.repairs.items()))
    for w in scene.warnings:
        print(f"warning: {w}")
    return 0


def cmd_plan(args) -> int:
    from viewer.render.graph.framegraph import format_plan
    from viewer.render.graph.pipeline import describe_frame, plan
    from viewer.scene import load_scene

    settings = build_settings(args)
    check_shutter(args.shutter, args.time)
    if args.playing and args.shutter is not None:
        raise ViewerError("--playing plans the window's frame, which has no shutter: give one or the other")
    scene = load_scene(args.scene)
    print_warnings(scene)
    select_variant(scene, args)
    size = parse_size(args.size)
    camera = build_camera(args, scene, size) if args.camera is not None else scene.default_camera(size[0] / size[1], args.time)
    p = plan(scene, settings, size, software=_software_gl(), time=args.time, shutter=args.shutter, playing=args.playing,
             camera=camera)
    frame = describe_frame(scene, args.time, args.shutter, args.playing)
    if args.json:
        out = p.to_dict()
        out["frame"] = {"time": args.time, "shutter": args.shutter, "playing": args.playing, "description": frame}
        print(json.dumps(out, indent=2))
    else:
        print(f"frame: {frame}")
        print(format_plan(p))
    return 0


def check_shutter(shutter, time: float = 0.0) -> None:
    """--time and --shutter, as render and plan take them."""
    if not np.isfinite(time):
        raise ViewerError(f"bad --time {time}: expected a finite number of seconds")
    if shutter is not None and not (np.isfinite(shutter) and shutter >= 0):
        raise ViewerError(f"bad --shutter {shutter}: expected seconds >= 0")


def _software_gl() -> bool:
    """Whether a render on this machine would be on software GL, without making a context (which
    would change the caller's current one): no GPU device node means Mesa's llvmpipe."""
    import glob

    return not (glob.glob("/dev/dri/renderD*") or glob.glob("/dev/nvidia[0-9]*"))


# ---- argument parsing -------------------------------------------------------------------


def _common(p: argparse.ArgumentParser, scene=True, size="1280x720") -> None:
    if scene:
        p.add_argument("scene", nargs="?", default=DEFAULT_SCENE, help="a .gltf/.glb/.obj path or demo:NAME (default demo:atrium)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a setting, e.g. render.exposure=1.5")
    p.add_argument("--settings", metavar="FILE", help="a JSON settings file")
    from viewer.render.graph.views import view_names

    p.add_argument("--view", help="what to show: final (default) or a debug view (" + ", ".join(view_names()[1:]) + ")")
    p.add_argument("--size", default=size, help=f"WxH in pixels (default {size})")
    p.add_argument("--camera", type=int, metavar="N", help="view through the file's camera N, its shot kept whole "
                   "(viewer info lists them; default: a camera framing the whole animation)")
    p.add_argument("--variant", metavar="NAME", help="draw the file's material variant NAME (KHR_materials_variants; "
                   "viewer info lists them)")


def build_parser() -> argparse.ArgumentParser:
    from viewer.render.graph.views import view_names

    parser = _Parser(prog="viewer", description="A deferred-shading viewer for glTF 2.0 and OBJ scenes.")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)

    r = sub.add_parser("render", help="render one frame headless to a PNG")
    _common(r)
    r.add_argument("-o", "--output", required=True, help="the PNG to write")
    r.add_argument("--look-from", metavar="X,Y,Z")
    r.add_argument("--look-at", metavar="X,Y,Z")
    r.add_argument("--fov", type=float, metavar="DEG", help="vertical field of view in degrees")
    r.add_argument("--time", type=float, default=0.0, help="animation time in seconds")
    r.add_argument("--shutter", type=float, help="render the frame at --time with the motion since time - SHUTTER (motion blur)")
    r.add_argument("--accumulate", type=positive_int, metavar="N",
                   help="still-frame refinement: average N frames, each at a new sub-pixel position (Halton 2, 3) "
                        "and with new samples of AO, shadows and the environment: N x supersampling")
    r.add_argument("--gbuffer-out", metavar="DIR", help="also write the decoded G-buffer as .npy files")
    r.add_argument("--stats", action="store_true", help="print ms per pass and the G-buffer's memory")
    r.add_argument("--stats-frames", type=positive_int, default=STATS_FRAMES, metavar="N",
                   help="with --stats: time N frames after the first and print the medians")
    r.add_argument("--ref-samples", type=positive_int, default=256, help="rays per pixel of the reference AO (views ao_reference, ao_error)")
    r.epilog = "views: " + ", ".join(view_names())
    r.set_defaults(func=cmd_render)

    v = sub.add_parser("view", help="open the interactive viewer (the default command)")
    _common(v)  # the window opens at --size (1280x720, the size the benches measure)
    v.add_argument("--frames", type=positive_int, help="run this many frames, then exit (for scripts and tests)")
    v.add_argument("--screenshot", metavar="FILE", help="save the window, panel included, as PNG after --frames N frames (default 1), then exit")
    v.add_argument("--window", default="pyglet", choices=("pyglet", "glfw"), help="moderngl-window backend")
    v.add_argument("--orbit-seconds", type=float, default=0.0, metavar="S",
                   help="turn the orbit camera at 45 deg/s for the first S seconds of wall time (measurement)")
    v.add_argument("--log", metavar="FILE.json", help="write each frame's time, render scale and state as JSON")
    v.set_defaults(func=cmd_view)

    i = sub.add_parser("info", help="print what a scene holds")
    i.add_argument("scene", help="a .gltf/.glb/.obj path or demo:NAME")
    i.set_defaults(func=cmd_info)

    p = sub.add_parser("plan", help="say which passes run for a scene and why the others do not")
    _common(p)
    p.add_argument("--json", action="store_true", help="print the plan as JSON")
    p.add_argument("--time", type=float, default=0.0, help="plan the frame at this animation time, as render --time does")
    p.add_argument("--shutter", type=float, help="with the motion since time - SHUTTER, as render --shutter does (motion blur)")
    p.add_argument("--playing", action="store_true", help="plan a frame of the window playing the clip instead of "
                   "the one instant `viewer render` draws")
    p.set_defaults(func=cmd_plan)
    b = sub.add_parser("bench", help="accuracy-against-time studies: tables, JSON and plots")
    bsub = b.add_subparsers(dest="bench", parser_class=_Parser, required=True)
    ao = _bench_parser(bsub, "ao", "SSAO methods x samples x blur against ray-traced AO")
    ao.add_argument("scenes", nargs="*", help="scenes (default demo:atrium demo:cornell)")
    ao.add_argument("--samples", help="comma-separated sample counts (default 4,8,16,32,64)")
    ao.add_argument("--ref-samples", type=positive_int, default=256, help="rays per pixel of the reference")
    ao.add_argument("--resolutions", default="full", help="comma-separated: full, half")
    ao.add_argument("--tune", action="store_true", help="fit ssao.power and ssao.bias on held-in views and report them "
                    "on held-out ones (viewer/bench/ao_tune.py) instead of the table")
    li = _bench_parser(bsub, "lights", "frame ms against light count for volumes, tiled and forward")
    li.add_argument("scene", nargs="?", default="demo:atrium", help="a demo that takes ?lights=N (default demo:atrium)")
    li.add_argument("--counts", default="1,16,64,256,1024,4096", metavar="N,N,...", help="light counts, one row each")
    fi = _bench_parser(bsub, "filters", "AA, motion blur and bloom: ms and error against their references")
    fi.add_argument("scene", nargs="?", default="demo:atrium")
    fi.add_argument("--orbit-frames", type=positive_int, default=32, metavar="N",
                    help="frames of the scripted orbit that temporal AA is measured over (0: no orbit rows)")
    pl = _bench_parser(bsub, "plan", "frame ms of the pruned plan against every pass forced on")
    pl.add_argument("scenes", nargs="*", help="scenes; shared:REL names ../shared/assets/REL (default: a few of each kind)")
    pr = _bench_parser(bsub, "precision", "G-buffer position and normal encodings: bytes against error", size="640x360")
    pr.add_argument("scene", nargs="?", default="demo:atrium")
    so = _bench_parser(bsub, "soak", "a long run toggling views, effects and sizes: GL object and memory drift")
    so.add_argument("scene", nargs="?", default="demo:atrium?lights=256")
    so.add_argument("--toggle-every", type=positive_int, default=100, help="frames between settings changes")
    so.add_argument("--resize-every", type=positive_int, default=500, help="frames between size changes")
    so.set_defaults(frames=10000)
    next(a for a in so._actions if a.dest == "frames").help = "frames to run in all (default 10000)"
    al = bsub.add_parser("all", help="every benchmark into one report.md with its tables and plots")
    al.add_argument("--out", required=True, metavar="DIR", help="where report.md, the JSON and the plots go")
    al.add_argument("--quick", action="store_true", help="small sizes and few frames: checks that all run")
    al.set_defaults(func=lambda a: _bench("everything", a))
    fr = _bench_parser(bsub, "frame", "ms per pass of the default frame in calibration units, the window's frame "
                       "interval while orbiting, G-buffer ms against the instance count")
    fr.add_argument("scene", nargs="?", default="demo:atrium")
    fr.add_argument("--window-seconds", type=float, default=6.0, help="orbit this long in a window (0: no window rows)")
    fr.add_argument("--instances", metavar="N,N,...", help="instance counts for the G-buffer rows (default 100 to 100000)")
    sh = _bench_parser(bsub, "shadows", "shadow maps x sizes x PCF filters against ray-traced shadows: error and ms")
    sh.add_argument("scenes", nargs="*", help="scenes; shared:REL names ../shared/assets/REL (default: demo:atrium, "
                    "demo:spheres, shared:CornellBox/CornellBox-Original.obj)")
    _bench_parser(bsub, "ibl", "image-based lighting: white furnace, Monte Carlo reference, ms")
    co = _bench_parser(bsub, "converge", "still-frame refinement: edges, environment light and AO against their "
                       "references by frame count and ms", size="640x360")
    co.add_argument("scenes", nargs="*", help=f"scenes; shared:REL names ../shared/assets/REL (default: demo:atrium, "
                    "shared:DamagedHelmet/glTF-Binary/DamagedHelmet.glb)")
    _bench_parser(bsub, "materials", "the material extensions against their float64 reference: error, furnace, ms")
    _bench_parser(bsub, "transmission", "light through surfaces against a float64 ray tracer, by roughness; ms of the copy")
    st = _bench_parser(bsub, "stability", "the numerically hard cases: finiteness and error against each bound")
    st.add_argument("cases", nargs="*", help="case names (default: all)")
    return parser


def _bench_parser(bsub, name: str, help: str, size: str = "1280x720"):
    """A `viewer bench NAME` parser with the options every benchmark takes."""
    b = bsub.add_parser(name, help=help)
    b.add_argument("--size", default=size, metavar="WxH", help=f"render size (default {size})")
    b.add_argument("--frames", type=positive_int, default=5, help="timed frames per row (median)")
    b.add_argument("--json", metavar="FILE", help="also write the rows as JSON")
    b.add_argument("--plot", metavar="FILE.png", help="also draw the plot")
    b.set_defaults(func=lambda a: _bench(name, a))
    return b


def _bench(name: str, args) -> int:
    import importlib

    from viewer.bench import common

    common.start_rows()
    if name == "ao" and getattr(args, "tune", False):
        name = "ao_tune"  # bench ao --tune: viewer/bench/ao_tune.py
    try:
        return importlib.import_module(f"viewer.bench.{name}").main(args)
    except KeyboardInterrupt:  # Ctrl-C: keep what was measured
        return common.interrupted(args)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if not os.environ.get("VIEWER_DEBUG"):
        # Libraries warn about what they survive (numpy overflow in a corrupt file, deprecations);
        # the user gets our one-line messages instead. VIEWER_DEBUG=1 shows them.
        warnings.simplefilter("ignore")
    try:
        parser = build_parser()
        argv = join_negative_vectors(list(argv))
        if argv and argv[0] not in COMMANDS and argv[0] not in ("-h", "--help"):
            argv = ["view", *argv]  # the bare form: `viewer demo:cornell`, `viewer --frames 2 --screenshot x.png`
        args = parser.parse_args(argv)
        if args.command is None:  # plain `viewer` opens the default scene
            args = parser.parse_args(["view"])
        return int(args.func(args) or 0)
    except ViewerError as exc:
        print(f"viewer: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # the reader went away (`| head`): a quiet exit
        _quiet_stdout()
        return 0
