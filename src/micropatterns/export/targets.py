"""WGSL, HLSL, Godot and MaterialX includes of a bake, translated from its flattened GLSL include
(Godot's from the GLSL ES one: :mod:`micropatterns.export.godot`; MaterialX's, the GLSL one
preprocessed by ``glslangValidator -E`` with its samplers as parameters:
:mod:`micropatterns.export.mtlx`).

The one library (``shaders/library.glsl``, flattened with this bake's values by
:func:`micropatterns.export.include.include_source`) is translated, never rewritten by hand:

1. the GLSL 3.30 include becomes Vulkan GLSL (:func:`vulkan_glsl`): ``#version 450``, each
   ``uniform sampler2D X`` a ``texture2D X_t`` + ``sampler X_s`` pair at ``set 0``, bindings
   ``2i`` / ``2i + 1`` (``#define X sampler2D(X_t, X_s)`` keeps ``textureLod(X, ...)``
   working), ASCII comments, and a throwaway fragment ``main`` that calls every entry
   point (SPIR-V keeps only what ``main`` reaches);
2. ``glslangValidator -E`` resolves the preprocessor (naga's own chokes on the raw file);
3. **WGSL**: ``naga`` translates it; the overloads it renamed get the entry points'
   documented names (WGSL has no overloads), the throwaway ``main`` and its stage
   globals are cut;
4. **HLSL** (shader model 5.0): ``glslangValidator -V`` compiles it to SPIR-V and
   ``spirv-cross --hlsl`` writes HLSL (naga's HLSL back end always declares a 2048-entry
   sampler heap, which Unity and Unreal cannot bind). SPIR-V folds ``const`` scalars and
   names no constant arrays, so for HLSL the baked constants enter as initialised globals
   and leave as named ``static const`` again; registers are renumbered ``t<i>`` / ``s<i>``.

Every translation checks that each documented entry point came out with its signature and
fails loudly otherwise. The tools are needed at bake time only, for these targets; the
versions used are written in each file's header. MSL (``spirv-cross --msl``) is left out:
nothing here can compile Metal to check it.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from pathlib import Path

from ..errors import MicropatternsError
from .engine_files import engine_files
from .godot import godot_body
from .include import DEFAULT_TARGETS, INCLUDE_FILES, include_constants, include_source, samplers
from .mtlx import MTLX_DOCUMENT, mtlx_files
from .osl import osl_body, osl_shader
from .target_text import Item, header_lines, items, join_items, split_params

__all__ = ["TOOLS", "NAGA_VERSION", "check_targets", "missing_tools", "parse_targets", "preprocessed", "run_tool",
           "target_source", "target_files", "tool_versions", "vulkan_glsl"]

#: The naga release whose names the WGSL renaming expects (it renames overloads ``name_1``).
NAGA_VERSION = "30.0.1"
#: External tool -> how to install it.
TOOLS = {
    "glslangValidator": "apt-get install glslang-tools",
    "spirv-cross": "apt-get install spirv-cross",
    "naga": f"cargo install naga-cli --version {NAGA_VERSION} --locked",
}
#: What each translated target runs.
_NEEDS = {"wgsl": ("glslangValidator", "naga"), "hlsl": ("glslangValidator", "spirv-cross"),
          "osl": ("glslangValidator",), "mtlx": ("glslangValidator",)}

#: The throwaway entry point's stage variables (cut from the output).
_IN, _OUT = "mp_target_uv", "mp_target_out"
_MAIN = f"""
layout(location = 0) in vec2 {_IN};
layout(location = 0) out vec4 {_OUT};
// Calls every entry point: SPIR-V keeps only the functions main reaches.
void main()
{{
    vec2 uv = {_IN};
    vec3 c = mp_filtered(uv) + mp_filtered_grad(uv, dFdx(uv), dFdy(uv)) + mp_naive(uv)
           + mp_naive_grad(uv, dFdx(uv), dFdy(uv)) + mp_unfiltered(uv);
    {_OUT} = vec4(mp_linear_to_srgb(c), 1.0);@SLOPES@
}}
"""
#: What the throwaway main adds for a bake with a slope pair: a call of each of its entry points.
_SLOPE_CALLS = """
    vec2 mean;
    vec3 cov;
    mp_filtered_slopes(uv, dFdx(uv), dFdy(uv), mean, cov);
    vec4 an = mp_ggx_anisotropic(cov, 0.5);
    {_OUT} += vec4(mp_filtered_normal(uv, dFdx(uv), dFdy(uv)) + mp_three_anisotropy(an),
                   mp_filtered_roughness(uv, dFdx(uv), dFdy(uv), 0.5) + mp_engine_roughness(mp_ggx_isotropic(cov, 0.5)));"""

#: The documented entry points (GLSL types): name -> (parameter types, return type).
_GLSL_ENTRY_POINTS = {
    "mp_filtered": (("vec2",), "vec3"),
    "mp_filtered_grad": (("vec2",) * 3, "vec3"),
    "mp_naive": (("vec2",), "vec3"),
    "mp_naive_grad": (("vec2",) * 3, "vec3"),
    "mp_unfiltered": (("vec2",), "vec3"),
    "mp_linear_to_srgb": (("vec3",), "vec3"),
}
_TYPES = {"wgsl": lambda t: f"{t}<f32>", "hlsl": lambda t: "float" + t[-1], "godot": lambda t: t,
          "osl": lambda t: "vector" if t == "vec3" else t}
#: The entry points each translation must yield: target -> name -> (parameter types, return type).
#: The entry points of a bake with a slope pair (slopes.glsl), as _GLSL_ENTRY_POINTS; "out T" is
#: an out parameter (WGSL: a function pointer).
_GLSL_SLOPE_ENTRY_POINTS = {
    "mp_filtered_slopes": (("vec2",) * 3 + ("out vec2", "out vec3"), "void"),
    "mp_filtered_normal": (("vec2",) * 3, "vec3"),
    "mp_filtered_roughness": (("vec2",) * 3 + ("float",), "float"),
    "mp_ggx_anisotropic": (("vec3", "float"), "vec4"),
    "mp_ggx_isotropic": (("vec3", "float"), "float"),
    "mp_engine_roughness": (("float",), "float"),
    "mp_three_anisotropy": (("vec4",), "vec3"),
}
_SCALARS = {"wgsl": {"float": "f32", "void": None}, "hlsl": {"float": "float", "void": "void"},
            "godot": {"float": "float", "void": "void"}, "osl": {"float": "float", "void": "void"}}


def _typed(target: str, t: str):
    """A GLSL parameter or return type in ``target``'s spelling (None: WGSL's no return type)."""
    if t.startswith("out "):
        inner = _typed(target, t[4:])
        return {"wgsl": f"ptr<function, {inner}>", "osl": f"output {inner}"}.get(target, f"out {inner}")
    if t in _SCALARS[target]:
        return _SCALARS[target][t]
    return _TYPES[target](t)


def _entry_points(glsl: dict) -> dict:
    return {target: {name: (tuple(_typed(target, p) for p in params), _typed(target, ret))
                     for name, (params, ret) in glsl.items()}
            for target in _TYPES}


ENTRY_POINTS = _entry_points(_GLSL_ENTRY_POINTS)
#: The slope pair's entry points each translation must yield too (bakes with ``slopes``).
SLOPE_ENTRY_POINTS = _entry_points(_GLSL_SLOPE_ENTRY_POINTS)
#: The GLSL overloads WGSL cannot have: the explicit-footprint one is renamed to this suffix
#: (``mp_filtered_grad`` wraps it, as in GLSL), the derivative one keeps the name.
OVERLOAD_SUFFIX = "_footprint"

_SAMPLER = re.compile(r"^\s*uniform\s+sampler2D\s+(\w+)\s*;.*$")
_CONST = re.compile(r"^const\s+(\w+)\s+(\w+)\s*(\[[^\]]*\])?\s*=")


# ------------------------------------------------------------------------------ targets

def parse_targets(text: str) -> tuple[str, ...]:
    """The targets of ``--targets`` (comma separated), in :data:`INCLUDE_FILES` order.

    Raises
    ------
    MicropatternsError
        An empty list or an unknown name (the message lists the known ones).
    """
    names = [t.strip() for t in text.split(",") if t.strip()]
    unknown = [t for t in names if t not in INCLUDE_FILES]
    if unknown or not names:
        raise MicropatternsError(f"unknown shader target {', '.join(unknown) or repr(text)}: "
                                 f"use a comma-separated list of {', '.join(INCLUDE_FILES)}")
    return tuple(t for t in INCLUDE_FILES if t in names)


def missing_tools(targets) -> list[str]:
    """The external tools ``targets`` need that are not on the PATH."""
    need = [tool for t in targets for tool in _NEEDS.get(t, ())]
    return [tool for tool in dict.fromkeys(need) if shutil.which(tool) is None]


def check_targets(targets) -> tuple[str, ...]:
    """``targets`` in :data:`INCLUDE_FILES` order, once each; fails before any work if a target
    is unknown or one of its tools is missing.

    Raises
    ------
    MicropatternsError
        One line naming the target, the tool and its install command.
    """
    targets = parse_targets(",".join(targets))
    for t in targets:
        for tool in _NEEDS.get(t, ()):
            if shutil.which(tool) is None:
                raise MicropatternsError(f"the {t} target needs {tool}, which is not on the PATH: "
                                         f"{TOOLS[tool]} (or leave {t} out of --targets)")
    return targets


def run_tool(args: list[str], what: str) -> str:
    """The stdout of an external tool (:data:`TOOLS`); one line naming the tool, ``what`` it was
    doing and its first message when it is missing, runs over 300 s or fails."""
    try:
        r = subprocess.run(args, capture_output=True, text=True, timeout=300)
    except FileNotFoundError:
        raise MicropatternsError(f"{args[0]} is not on the PATH: {TOOLS[args[0]]}") from None
    except subprocess.TimeoutExpired:
        raise MicropatternsError(f"{args[0]} ran over 300 s {what}") from None
    if r.returncode != 0:
        first = next((ln for ln in (r.stderr + r.stdout).splitlines() if ln.strip()), "no message")
        raise MicropatternsError(f"{args[0]} failed {what}: {first.strip()}")
    return r.stdout


def tool_versions(target: str) -> dict:
    """``{tool: version}`` of the tools ``target`` runs, as the header records them.

    Raises
    ------
    MicropatternsError
        A tool is missing, or naga is not :data:`NAGA_VERSION` (its renaming of overloads
        is what the WGSL step expects).
    """
    check_targets([target])
    out = {}
    for tool in _NEEDS.get(target, ()):
        if tool == "glslangValidator":
            text = run_tool([tool, "--version"], "to report its version")
            out[tool] = re.search(r"Glslang Version:\s*(\S+)", text).group(1)
        elif tool == "naga":
            out[tool] = run_tool([tool, "--version"], "to report its version").strip().split()[-1]
            if out[tool] != NAGA_VERSION:
                raise MicropatternsError(f"the wgsl target needs naga {NAGA_VERSION}, found {out[tool]}: "
                                         f"{TOOLS['naga']}")
        else:
            # spirv-cross has no --version; its package says, where there is one.
            pkg = shutil.which("dpkg-query") and subprocess.run(
                ["dpkg-query", "-W", "-f=${Version}", "spirv-cross"], capture_output=True, text=True)
            out[tool] = pkg.stdout.strip() if pkg and pkg.returncode == 0 and pkg.stdout.strip() else "unknown"
    return out


# ------------------------------------------------------------------------------ GLSL side

def vulkan_glsl(manifest: dict, *, named_constants: bool = False) -> str:
    """The bake's GLSL 3.30 include as a Vulkan GLSL fragment shader for the translators.

    Parameters
    ----------
    manifest : dict
        A bake manifest.
    named_constants : bool
        Declare the file-scope constants as initialised globals (SPIR-V names those; its
        constants have no names), for the HLSL step to turn back into ``static const``.

    Returns
    -------
    str
        ``#version 450``, the include with each sampler a texture + sampler pair (set 0,
        bindings ``2i`` and ``2i + 1``, i the sampler's place in :data:`SAMPLERS`), ASCII only,
        and a fragment ``main`` calling every entry point.
    """
    order = list(samplers(manifest))
    lines = ["#version 450"]
    for line in include_source(manifest, "glsl").splitlines():
        m = _SAMPLER.match(line)
        if m:
            name = m.group(1)
            i = order.index(name)
            lines += [f"layout(set = 0, binding = {2 * i}) uniform texture2D {name}_t;",
                      f"layout(set = 0, binding = {2 * i + 1}) uniform sampler {name}_s;",
                      f"#define {name} sampler2D({name}_t, {name}_s)"]
            continue
        if named_constants:
            line = _CONST.sub(lambda c: f"{c.group(1)} {c.group(2)}{c.group(3) or ''} =", line)
        # Only comments hold non-ASCII (σ, ≥, ...); the translators' lexers take ASCII.
        lines.append(line.encode("ascii", "replace").decode("ascii"))
    calls = _SLOPE_CALLS.replace("{_OUT}", _OUT) if "slopes" in manifest else ""
    return "\n".join(lines) + "\n" + _MAIN.replace("@SLOPES@", calls)


def preprocessed(tmp: Path, source: str, stage: str = "frag") -> Path:
    """``source`` (a ``stage`` shader) through ``glslangValidator -E``, as a file in ``tmp``."""
    src = tmp / f"library.{stage}"
    src.write_text(source, encoding="ascii")
    out = tmp / f"pre.{stage}"
    out.write_text(run_tool(["glslangValidator", "-E", "-S", stage, str(src)], "preprocessing the library"),
                   encoding="ascii")
    return out


def naga_wgsl(tmp: Path, source: str, stage: str, doing: str) -> str:
    """The WGSL naga writes for ``source`` (a Vulkan GLSL ``stage`` shader), preprocessed first:
    the one naga command line of the library's and the GPU build's translations."""
    out = tmp / "out.wgsl"
    run_tool(["naga", "--input-kind", "glsl", "--shader-stage", stage, str(preprocessed(tmp, source, stage)),
              str(out)], doing)
    return out.read_text(encoding="utf-8")


# ------------------------------------------------------------------------------ WGSL

def _wgsl_rename(text: str) -> str:
    """Give naga's overload names (``mp_filtered`` 3 arguments, ``mp_filtered_1`` 1) the
    documented ones; ``text`` is scanned once, so no name is renamed twice."""
    sigs = {m.group(1): m.group(2) for m in re.finditer(r"^fn (\w+)\((.*)\) ->", text, re.M)}
    mapping = {}
    for base in ("mp_filtered", "mp_naive"):
        for name, params in sigs.items():
            if re.fullmatch(re.escape(base) + r"(_\d+)?", name):
                arity = len(split_params(params))
                mapping[name] = base if arity == 1 else base + OVERLOAD_SUFFIX
    clash = [n for n in mapping.values() if n in sigs and n not in mapping]
    if clash:
        raise MicropatternsError(f"naga's WGSL already has {', '.join(clash)}: update "
                                 "micropatterns.export.targets")
    if not mapping:
        return text
    return re.sub(r"\b(" + "|".join(map(re.escape, mapping)) + r")\b", lambda m: mapping[m.group(1)], text)


def _check_signatures(text: str, target: str, slopes: bool = False) -> None:
    if target == "wgsl":
        found = {(m.group(1), tuple(p.split(":", 1)[1].strip() for p in split_params(m.group(2))), m.group(4))
                 for m in re.finditer(r"^fn (\w+)\((.*)\)( -> (\S+))? \{$", text, re.M)}
    else:
        found = {(m.group(2), tuple(p.rsplit(" ", 1)[0] for p in split_params(m.group(3))), m.group(1))
                 for m in re.finditer(r"^(\w+) (\w+)\((.*)\)$", text, re.M)}
    wanted = {**ENTRY_POINTS[target], **(SLOPE_ENTRY_POINTS[target] if slopes else {})}
    lost = [f"{name}({', '.join(params)}) -> {ret}" for name, (params, ret) in wanted.items()
            if (name, params, ret) not in found]
    if lost:
        raise MicropatternsError(f"the {target} translation lacks {'; '.join(lost)}: the tools' output "
                                 "changed, update micropatterns.export.targets")


def _wgsl_body(tmp: Path, manifest: dict) -> str:
    kept = []
    for item in items(naga_wgsl(tmp, vulkan_glsl(manifest), "frag", "translating to WGSL")):
        # The throwaway main, its output struct and its private stage globals.
        if item.name in ("main", "main_1", "FragmentOutput") or re.search(
                rf"\bvar<private> ({_IN}|{_OUT})\w*:", item.text):
            continue
        kept.append(item)
    text = _wgsl_rename(join_items(kept))
    _check_signatures(text, "wgsl", "slopes" in manifest)
    return text


# ------------------------------------------------------------------------------ HLSL

def _hlsl_body(tmp: Path, manifest: dict) -> str:
    pre = preprocessed(tmp, vulkan_glsl(manifest, named_constants=True))
    spv = tmp / "library.spv"
    run_tool(["glslangValidator", "-V", "--target-env", "vulkan1.0", "-S", "frag", str(pre), "-o", str(spv)],
         "compiling the library to SPIR-V")
    text = run_tool(["spirv-cross", str(spv), "--hlsl", "--shader-model", "50"], "translating to HLSL")
    parts = items(text)
    byname = {it.name: it for it in parts}
    # glslang stores the globals' initial values at the top of main: read them back.
    main = byname.get("frag_main")
    if main is None:
        raise MicropatternsError("spirv-cross wrote no frag_main: update micropatterns.export.targets")
    values = dict(re.findall(r"^\s+(\w+) = (.+);$", main.text, re.M))
    arrays = {it.name: re.search(r"= (\{.*\});$", it.text).group(1) for it in parts
              if re.fullmatch(r"_\d+", it.name or "") and it.text.startswith("static const")}
    const_names = set(re.findall(r"^const\s+\w+\s+(\w+)", include_source(manifest, "glsl"), re.M))
    kept: list[Item] = []
    for it in parts:
        if it.name in ("frag_main", "main", "SPIRV_Cross_Input", "SPIRV_Cross_Output", _IN, _OUT):
            continue
        if it.name in arrays:
            continue   # inlined into the named constant below
        m = re.fullmatch(r"static (\w+) (\w+)(\[\d+\])?;", it.text)
        if m and m.group(2) in const_names:
            if m.group(2) not in values:
                raise MicropatternsError(f"spirv-cross gave {m.group(2)} no value: update micropatterns.export.targets")
            value = values[m.group(2)]
            it = Item(it.name, f"static const {m.group(1)} {m.group(2)}{m.group(3) or ''} = "
                               f"{arrays.get(value, value)};")
        kept.append(it)
    body = join_items(kept)
    left = sorted(n for n in arrays if re.search(rf"\b{n}\b", body))
    if left:
        raise MicropatternsError(f"the HLSL still reads {', '.join(left)}: update micropatterns.export.targets")
    # Texture i at t<i>, its sampler at s<i> (the SPIR-V bindings were 2i, 2i + 1).
    body = re.sub(r"register\(t(\d+)\)", lambda r: f"register(t{int(r.group(1)) // 2})", body)
    body = re.sub(r"register\(s(\d+)\)", lambda r: f"register(s{int(r.group(1)) // 2})", body)
    # spirv-cross writes an out parameter that is only written after a loop as inout
    # (mp_filtered_slopes, since its probe walk became a counted loop); the GLSL says out, and
    # an inout of an unset variable is a warning in D3D's compilers: give the entry points the
    # GLSL's qualifiers back.
    outs = [name for name, (params, _) in {**_GLSL_ENTRY_POINTS, **_GLSL_SLOPE_ENTRY_POINTS}.items()
            if any(p.startswith("out ") for p in params)]
    body = re.sub(rf"^(\w+ (?:{'|'.join(outs)})\(.*)$", lambda m: m.group(1).replace("inout ", "out "), body,
                  flags=re.M)
    _check_signatures(body, "hlsl", "slopes" in manifest)
    return body


# ------------------------------------------------------------------------------ files

def target_source(manifest: dict, target: str) -> str:
    """The include of the bake ``manifest`` for ``target``.

    Parameters
    ----------
    manifest : dict
        A bake manifest.
    target : str
        A key of :data:`INCLUDE_FILES`: ``glsl`` and ``es300`` are
        :func:`micropatterns.export.include.include_source`; ``wgsl`` and ``hlsl`` are
        translated from the ``glsl`` one (module docstring).

    Returns
    -------
    str
        The file's text: a header (bindings, sampler settings, entry points, baked values,
        tool versions), then the translated library.

    Raises
    ------
    MicropatternsError
        ``target`` is unknown, a tool is missing or failed, or an entry point did not come
        out of the translation.
    """
    parse_targets(target)
    if target in ("glsl", "es300"):
        return include_source(manifest, target)
    if target == "mtlx":
        return _mtlx_files(manifest)[MTLX_DOCUMENT]
    versions = tool_versions(target)
    cut: list[str] = []
    if target == "godot":
        srgb = manifest.get("files", {}).get("colour_table", {}).get("dtype") == "srgb8"
        body, cut = godot_body(include_source(manifest, "es300"), srgb)
        _check_signatures(body, target)
    elif target == "osl":
        body, cut = osl_body(manifest)
        body += "\n" + osl_shader("slopes" in manifest)
        _check_signatures(body, target, "slopes" in manifest)
    else:
        with tempfile.TemporaryDirectory(prefix="micropatterns-target-") as tmp:
            body = (_wgsl_body if target == "wgsl" else _hlsl_body)(Path(tmp), manifest)
    consts = sorted(include_constants(manifest))
    head = header_lines(manifest, target, INCLUDE_FILES[target], versions, consts, OVERLOAD_SUFFIX, cut)
    return "\n".join(head) + "\n\n" + body.rstrip("\n") + "\n"


def target_files(manifest: dict, targets=DEFAULT_TARGETS) -> dict:
    """``{file name: text}`` of the includes of ``targets`` (keys of :data:`INCLUDE_FILES`) and
    the engine files derived from them (:mod:`micropatterns.export.engine_files`)."""
    files = {INCLUDE_FILES[t]: target_source(manifest, t) for t in targets if t != "mtlx"}
    if "mtlx" in targets:
        files.update(_mtlx_files(manifest))
    return {**files, **engine_files(files)}


def _mtlx_files(manifest: dict) -> dict:
    """The MaterialX target's files (:mod:`micropatterns.export.mtlx`), from the GLSL include
    through glslang's preprocessor, and the OSL library for genosl when the bake has ``osl`` too."""
    tool_versions("mtlx")
    source = "#version 330 core\n" + include_source(manifest, "glsl").encode("ascii", "replace").decode("ascii")
    with tempfile.TemporaryDirectory(prefix="micropatterns-target-") as tmp:
        pre = preprocessed(Path(tmp), source).read_text(encoding="ascii")
    osl = osl_body(manifest)[0] if "osl" in manifest.get("shaders", {}).get("targets", ()) else None
    return mtlx_files(manifest, pre, osl)
