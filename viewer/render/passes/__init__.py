"""One module per render pass. Importing this package registers every standard pass
(viewer.render.registry); `order` places each in the frame, not the order of these imports."""

from viewer.render.passes import (  # noqa: F401  (imported to register)
    antialias,
    bloom,
    debug_views,
    forward,
    geometry,
    light_volumes,
    motion_blur,
    present,
    screen_lighting,
    ssao,
    tiled,
    tonemap,
    transparent,
)
