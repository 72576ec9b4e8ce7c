#version 430 core
// Depth only, for the shadow map (viewer/render/passes/shadows.py): the rasteriser writes the
// depth; there is no colour to write.

void main() {}
