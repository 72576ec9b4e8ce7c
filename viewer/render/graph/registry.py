"""The passes a renderer runs, gathered in one place.

A pass class joins every renderer made after it with `@register_pass`; its `order` places it in
the frame (see framegraph.Stage). The pipeline, the views, the settings' view list and the panel
all read this list, so a new pass needs no edit anywhere else."""

from __future__ import annotations

_PASSES: list[type] = []


def register_pass(cls: type) -> type:
    """Class decorator: the pass runs in every renderer made from now on."""
    if cls not in _PASSES:
        _PASSES.append(cls)
    return cls


def unregister_pass(cls: type) -> None:
    if cls in _PASSES:
        _PASSES.remove(cls)


def pass_classes() -> list[type]:
    """The registered passes in frame order (ties keep the order they registered in)."""
    return sorted(_PASSES, key=lambda c: c.order)
