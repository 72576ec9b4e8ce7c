"""One module per render pass. Importing this package imports every module in it, and so
registers every pass (viewer.render.graph.registry): a new pass module needs no edit here. Each pass's
`order`, not the order of these imports, places it in the frame."""

import importlib
import pkgutil

for _module in pkgutil.iter_modules(__path__):
    importlib.import_module(f"{__name__}.{_module.name}")
