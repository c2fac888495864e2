"""The GPU path: GLSL assembly, context, uniforms, textures and renderers (moderngl, imported lazily)."""

