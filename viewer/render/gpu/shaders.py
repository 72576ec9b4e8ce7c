"""GLSL files: find them, resolve `#include "file"`, compile, and report errors by file and line.

Shaders live in the top-level `shaders/` folder of a checkout, or in the installed package
`viewer.shaders` after `pip install .`. Each included file gets its own `#line N ID` numbering,
so that a driver message `0:12(5): error ...` is mapped back to `common/brdf.glsl:12`.
Generated snippets (the G-buffer layout) are registered as virtual files.
"""

from __future__ import annotations

import re
from pathlib import Path

import moderngl

from viewer.errors import GLSetupError

_INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"\s*$')
# Mesa: "0:12(5): error: ...", NVIDIA: "0(12) : error ...", AMD: "ERROR: 0:12: ..."
_DRIVER_LINE = re.compile(r"(\d+)[:(](\d+)\)?")


def shader_dir() -> Path:
    """The folder holding the GLSL sources, in a checkout or in an installed wheel."""
    here = Path(__file__).resolve().parents[2]  # viewer/ (this is viewer/render/gpu/shaders.py)
    for candidate in (here / "shaders", here.parent / "shaders"):
        if (candidate / "common").is_dir():
            return candidate
    raise GLSetupError("the shaders folder is missing: reinstall the viewer package")


class ShaderLibrary:
    """Compiles programs from shader files and caches them per context."""

    def __init__(self, ctx: moderngl.Context, root: Path | None = None):
        self.ctx = ctx
        self.root = root or shader_dir()
        self.virtual: dict[str, str] = {}
        self._programs: dict[tuple, moderngl.Program] = {}
        self._compute: dict[tuple, moderngl.ComputeShader] = {}

    def register(self, name: str, source: str) -> None:
        """A generated snippet that shaders can `#include` by name."""
        self.virtual[name] = source

    # ---- source assembly ----------------------------------------------------------------
    def source(self, name: str, defines: dict | None = None) -> tuple[str, list[str]]:
        """The expanded source of `name` and the file list indexed by #line source ids."""
        files: list[str] = []
        text = self._expand(name, files, stack=())
        lines = text.split("\n")
        if not lines[0].startswith("#version"):
            raise GLSetupError(f"{name}: the first line must be #version")
        header = [lines[0]] + [f"#define {k} {v}" for k, v in (defines or {}).items()]
        body = "\n".join(header + ["#line 2 0"] + lines[1:])
        return body, files

    def _read(self, name: str) -> str:
        if name in self.virtual:
            return self.virtual[name]
        path = self.root / name
        try:
            return path.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise GLSetupError(f"shader file not found: {path}") from None

    def _expand(self, name: str, files: list[str], stack: tuple) -> str:
        if name in stack:
            raise GLSetupError(f"{name}: circular #include via {' -> '.join(stack)}")
        file_id = len(files)
        files.append(name)
        out = []
        for number, line in enumerate(self._read(name).split("\n"), start=1):
            m = _INCLUDE.match(line)
            if m:
                out.append(self._expand(m.group(1), files, stack + (name,)))
                out.append(f"#line {number + 1} {file_id}")
            else:
                out.append(line)
        return "\n".join(out)

    # ---- compilation ----------------------------------------------------------------------
    def program(self, vertex: str, fragment: str, defines: dict | None = None) -> moderngl.Program:
        key = (vertex, fragment, tuple(sorted((defines or {}).items())))
        if key not in self._programs:
            vs, vfiles = self.source(vertex, defines)
            fs, ffiles = self.source(fragment, defines)
            try:
                self._programs[key] = self.ctx.program(vertex_shader=vs, fragment_shader=fs)
            except moderngl.Error as exc:
                raise GLSetupError(_explain(str(exc), {"vertex_shader": vfiles, "fragment_shader": ffiles},
                                            f"{vertex} + {fragment}")) from None
        return self._programs[key]

    def compute(self, name: str, defines: dict | None = None) -> moderngl.ComputeShader:
        key = (name, tuple(sorted((defines or {}).items())))
        if key not in self._compute:
            src, files = self.source(name, defines)
            try:
                self._compute[key] = self.ctx.compute_shader(src)
            except moderngl.Error as exc:
                raise GLSetupError(_explain(str(exc), {"compute_shader": files}, name)) from None
        return self._compute[key]

    def release(self) -> None:
        for p in self._programs.values():
            p.release()
        for c in self._compute.values():
            c.release()
        self._programs.clear()
        self._compute.clear()


def _explain(message: str, files_by_stage: dict[str, list[str]], what: str) -> str:
    """One line: `shaders/<file>:<line>: <driver message>` for the first error."""
    stage = next((s for s in files_by_stage if s in message), None)
    files = files_by_stage.get(stage) if stage else next(iter(files_by_stage.values()))
    for raw in message.splitlines():
        if "error" not in raw.lower():
            continue
        m = _DRIVER_LINE.search(raw)
        if m and files:
            file_id, line = int(m.group(1)), int(m.group(2))
            name = files[file_id] if file_id < len(files) else what
            text = raw[m.end():].lstrip(" :)")
            return f"shader {name}:{line}: {text.strip()}"
        return f"shader {what}: {raw.strip()}"
    return f"shader {what}: {' '.join(message.split())[:300]}"
