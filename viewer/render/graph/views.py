"""What a frame can show: the lit image, or one of the viewable outputs that passes publish.

Each pass declares its views (`Pass.views`): a name, a label, the target it shows and how the
debug-view shader shows it. This module gathers them from the registered passes, in frame order,
so that the settings' choices for `render.view`, the panel's view selector, the CLI's help and
the G-buffer overlay are all the same one list.
"""

from __future__ import annotations

from dataclasses import dataclass

from viewer.render.graph import registry


@dataclass(frozen=True)
class View:
    name: str
    label: str  # one line, for people
    source: str  # the target it shows, or "@alias" (a name the plan resolves, e.g. "@final")
    mode: str = "MODE_COLOR"  # how shaders/debug_view.frag shows it
    extra: tuple[str, ...] = ()  # further targets the mode reads (the ao_error view: the AO lighting used)
    overlay_slot: int | None = None  # its tile in the G-buffer overlay (the final image is tile 0)
    needs_input: str | None = None  # an array the caller must hand in: render(..., inputs={name: array})
    output: str = "debug"  # the target a frame of this view ends in


FINAL = View("final", "the lit, tone-mapped, filtered image", "@final", output="@final")


def all_views() -> list[View]:
    """Every view: the final image, then each registered pass's views in frame order."""
    out = [FINAL]
    for cls in registry.pass_classes():
        out.extend(cls.views)
    return out


def overlay_views() -> list[View]:
    """The G-buffer overlay's tiles: the final image, then every view with an overlay slot, in slot order."""
    return [FINAL] + sorted((v for v in all_views() if v.overlay_slot is not None), key=lambda v: v.overlay_slot)


def view_names() -> tuple[str, ...]:
    return tuple(v.name for v in all_views())


def find_view(name: str) -> View:
    for v in all_views():
        if v.name == name:
            return v
    raise KeyError(name)


def views_needing(input_name: str) -> tuple[str, ...]:
    """The views that show an array the renderer cannot make itself (e.g. the ray-traced AO)."""
    return tuple(v.name for v in all_views() if v.needs_input == input_name)


def view_showing(target: str) -> str:
    """The name of the first view whose source is `target` (e.g. the AO that lighting uses)."""
    return next(v.name for v in all_views() if v.source == target)
