"""The headless core: settings, the frame graph, one module per pass (viewer.render.passes).

Importing any part of it registers the standard passes, so that the pass list, the views and the
settings' choices that derive from them are complete wherever they are asked for."""

import viewer.render.passes  # noqa: F401,E402  (registers the standard passes)
