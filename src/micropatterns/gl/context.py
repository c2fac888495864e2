"""The headless OpenGL context (moderngl on EGL) and program building with one-line compile errors."""

from __future__ import annotations

from ..errors import MicropatternsError
from .glsl import assemble, first_error, read_shader

NO_CONTEXT = ("no GL context available (EGL): install libegl1 libegl-mesa0 libgl1-mesa-dri, "
              "or run where a GPU driver is present")
# The runtime lock (`make demo`) leaves moderngl out: that is not a missing system library.
# Only render draws the same image without it (bench --backend cpu times other things, the
# authors' baseline is their shader), so --backend cpu is offered for render.
NO_MODERNGL = ("moderngl is not installed (the GPU backend draws with it): run 'make install' or "
               "pip install 'micropatterns[gpu]', or render with --backend cpu")


def import_moderngl():
    """The ``moderngl`` module, imported where it is first needed (so that the runtime lock
    alone runs everything else); every module of this folder imports it through here.

    Raises
    ------
    MicropatternsError
        :data:`NO_MODERNGL` when moderngl cannot be imported.
    """
    try:
        import moderngl
    except ImportError:
        raise MicropatternsError(NO_MODERNGL) from None
    return moderngl


def build_program(ctx, fragment: str = "plane.frag", vertex: str = "quad.vert", *, target: str = "gl330",
                  defines=None, fragment_source: str | None = None, name: str | None = None):
    """Compile and link ``vertex`` + ``fragment`` (library names, or ``fragment_source`` text
    with includes) for ``target`` (``"gl330"``; ``"es300"`` where the driver also takes
    GLSL ES 3.00, as Mesa's desktop contexts do).

    Raises
    ------
    MicropatternsError
        One line: the shader, the stage and the first compiler (or linker) error line.
    """
    vs, vorig = assemble(read_shader(vertex), vertex, target, defines)
    if fragment_source is None:
        fs, forig = assemble(read_shader(fragment), fragment, target, defines)
        fname = fragment
    else:
        fname = name or "<fragment>"
        fs, forig = assemble(fragment_source, fname, target, defines)
    try:
        return ctx.program(vertex_shader=vs, fragment_shader=fs)
    except Exception as e:  # moderngl.Error
        log = str(e)
        if "GLSL Compiler failed" in log and "vertex_shader" in log.split("===", 1)[0]:
            stage, origins, shown = "vertex", vorig, vertex
        elif "GLSL Linker failed" in log:
            stage, origins, shown = "link", None, f"{vertex} + {fname}"
        else:
            stage, origins, shown = "fragment", forig, fname
        raise MicropatternsError(
            f"shader {shown} failed to {'link' if stage == 'link' else 'compile'} "
            f"({stage}): {first_error(log, origins)}"
        ) from None


# ------------------------------------------------------------------------------ context

_default_ctx = None


def create_context():
    """A headless moderngl context (EGL, OpenGL ≥ 3.3).

    Raises
    ------
    MicropatternsError
        No EGL/GL driver available (:data:`NO_CONTEXT`), or no moderngl
        (:data:`NO_MODERNGL`).
    """
    moderngl = import_moderngl()
    try:
        return moderngl.create_standalone_context(backend="egl", require=330)
    except Exception:
        raise MicropatternsError(NO_CONTEXT) from None


def default_context():
    """One shared context per process (:func:`create_context` on first use)."""
    global _default_ctx
    if _default_ctx is None:
        _default_ctx = create_context()
    return _default_ctx
