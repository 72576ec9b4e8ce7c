"""One module per render pass; `viewer.render.pipeline` puts them in order."""
