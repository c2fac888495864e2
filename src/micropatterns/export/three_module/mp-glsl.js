// mp-glsl.js — the GLSL that puts a micropatterns include on a three.js mesh (WebGLRenderer):
// the mappings' uv and footprint, and the per-draw ray uniform that makes the footprint exact.
// Written by `micropatterns bake` (micropatterns.export.three) into DIR/three/; do not edit.
//
// Why a ray uniform: the footprint is not dFdx(uv), whose differences over 2 x 2 pixel quads
// are far off near the horizon, and the position is not the interpolated world position,
// which a rasteriser gives only to about 1 % of a pixel (SwiftShader: 19 dB at the horizon of
// an 800 x 800 two-triangle plane). The pixel's ray is exact: mp_ray maps gl_FragCoord to the
// world ray through the pixel, scaled to view depth 1 (affine in the pixel for a perspective
// camera), so its change per pixel is a column of the matrix, and the point and footprint are
// the derivative of that ray meeting the triangle's plane. The interpolated position only
// gives the plane's distance (and the quad differences its normal).

import * as THREE from 'three';

/** The mappings a material can take: 'world' (a world plane), 'uv' (the mesh's uv), 'triplanar'. */
export const MAPPINGS = ['world', 'uv', 'triplanar'];
/** The include's entry points by filter, over a footprint (uv, dx, dy); unfiltered needs none. */
export const ENTRIES = { filtered: 'mp_filtered_grad', naive: 'mp_naive_grad', unfiltered: 'mp_unfiltered' };

/**
 * The uv expression (GLSL, of a vec3 `p`) for `axes`: two world axes, each optionally negated.
 * @param {string} axes - e.g. 'x,-z' (three's y-up ground plane, the default), 'x,y' (z-up).
 * @returns {string} a GLSL vec2 expression
 */
export function uvExpression(axes = 'x,-z') {
  const parts = String(axes).split(',').map((s) => s.trim());
  if (parts.length !== 2 || !parts.every((s) => /^-?[xyz]$/.test(s)) || parts[0].slice(-1) === parts[1].slice(-1))
    throw new Error(`micropatterns: axes ${JSON.stringify(axes)}: give two different world axes, e.g. 'x,-z' or 'x,y'`);
  return `vec2(${parts.map((s) => (s[0] === '-' ? `-p.${s[1]}` : `p.${s}`)).join(', ')})`;
}

/** The include's triplanar entry points by filter (mapping.glsl); unfiltered has none. */
export const TRIPLANAR = { filtered: 'mp_filtered_triplanar', naive: 'mp_naive_triplanar' };

// The pixel's ray and where it meets the fragment's triangle (mp_ray_plane, mapping.glsl, in
// three's frame: it is vector algebra, frame-free). hit: the point; dpx, dpy: its change per
// pixel right and DOWN (the include's convention; window y grows upwards); px, py: the quad
// differences of the world position, right and down. False (hit = world, the quad
// differences) for an orthographic camera, a plane seen edge-on, or a material whose mp_ray
// was never set (a user's own ShaderMaterial: see mp.rayUniform).
const RAY = /* glsl */ `uniform mat3 mp_ray;
vec3 mp_zup(vec3 v) { return vec3(v.x, -v.z, v.y); }   // three's y-up (x, y, z) is the library's (x, -z, y)
bool mp_three_hit(vec3 world, out vec3 hit, out vec3 dpx, out vec3 dpy, out vec3 px, out vec3 py) {
  px = dFdx(world);
  py = -dFdy(world);
  vec3 d = mp_ray * vec3(gl_FragCoord.xy, 1.0);
  bool exact = !isOrthographic && mp_ray_plane(cameraPosition, d, mp_ray[0], -mp_ray[1], cross(px, py), world, hit, dpx, dpy);
  if (!exact) {
    hit = world;
    dpx = px;
    dpy = py;
  }
  return exact;
}`;

// Per mapping: the varyings (declared, and written at the end of the vertex shader from
// `mp_pos`, the model-space position after three's own deformations, and three's `normal` and
// `uv` attributes), and mp_three(), the pattern's linear colour at the fragment, for the
// filter `filter`. Every derivative is taken in uniform control flow (the gradient floor's too:
// mp_filtered_triplanar reaches each lookup from every pixel, mapping.glsl).
const HIT = 'vec3 hit, dpx, dpy, px, py;\n  mp_three_hit(mp_world, hit, dpx, dpy, px, py);';
const MAPPING_GLSL = {
  world: (filter, axes) => ({
    varyings: ['vec3 mp_world'],
    vertex: 'mp_world = mp_model(mp_pos);',
    fragment: `vec2 mp_three_uv(vec3 p) { return mp_scale * ${uvExpression(axes)}; }
vec3 mp_three() {
  ${HIT}
  return ${call(ENTRIES[filter], 'mp_three_uv(hit)', 'mp_three_uv(dpx)', 'mp_three_uv(dpy)')};
}`,
  }),
  // The mesh's uv at the ray's hit (the interpolated one moved by its offset from the hit) and
  // its change over the footprint, exact on a triangle (mp_uv_delta).
  uv: (filter) => ({
    varyings: ['vec3 mp_world', 'vec2 mp_uv'],
    vertex: 'mp_world = mp_model(mp_pos);\n  mp_uv = uv;',
    fragment: `vec3 mp_three() {
  ${HIT}
  vec2 ux = dFdx(mp_uv), uy = -dFdy(mp_uv);
  return ${call(ENTRIES[filter], 'mp_scale * (mp_uv + mp_uv_delta(hit - mp_world, px, py, ux, uy))',
                'mp_scale * mp_uv_delta(dpx, px, py, ux, uy)', 'mp_scale * mp_uv_delta(dpy, px, py, ux, uy)')};
}`,
  }),
  // Three planar lookups in the library's z-up frame, blended by the shading normal.
  triplanar: (filter) => {
    if (!TRIPLANAR[filter]) throw new Error(`micropatterns: triplanar mapping with filter ${filter}: use filtered or naive`);
    return {
      varyings: ['vec3 mp_world', 'vec3 mp_normal'],
      vertex: 'mp_world = mp_model(mp_pos);\n  mp_normal = mp_model_normal(normal);',
      fragment: `vec3 mp_three() {
  ${HIT}
  return ${TRIPLANAR[filter]}(mp_zup(hit), mp_zup(dpx), mp_zup(dpy), mp_zup(normalize(mp_normal)), mp_scale);
}`,
    };
  },
};

function call(entry, uv, dx, dy) {
  return entry === ENTRIES.unfiltered ? `${entry}(${uv})` : `${entry}(${uv}, ${dx}, ${dy})`;
}

// mp_model(p): model space to world, with the instance's matrix when the mesh is instanced;
// mp_model_normal(n): a normal the same way (the inverse transpose: non-uniform scales too).
const MODEL = /* glsl */ `mat3 mp_model_linear() {
#ifdef USE_INSTANCING
  return mat3(modelMatrix) * mat3(instanceMatrix);
#else
  return mat3(modelMatrix);
#endif
}
vec3 mp_model(vec3 p) {
#ifdef USE_INSTANCING
  return (modelMatrix * instanceMatrix * vec4(p, 1.0)).xyz;
#else
  return (modelMatrix * vec4(p, 1.0)).xyz;
#endif
}
vec3 mp_model_normal(vec3 n) { return transpose(inverse(mp_model_linear())) * n; }`;

/**
 * The GLSL of one mapping: the varyings, the vertex statements and the fragment functions.
 * @param {string} include - The bake's GLSL ES 3.00 include.
 * @param {object} how - { mapping, axes, filter }.
 * @returns {{vertexHead: string, vertexBody: string, fragmentHead: string, key: string}}
 *   vertexHead / fragmentHead: global scope (before main); vertexBody: statements after three's
 *   project_vertex (it reads `transformed`); the fragment calls mp_three().
 */
export function mappingGLSL(include, { mapping = 'world', axes = 'x,-z', filter = 'filtered' } = {}) {
  if (!MAPPINGS.includes(mapping)) throw new Error(`micropatterns: mapping ${mapping}: use ${MAPPINGS.join(', ')}`);
  if (!ENTRIES[filter]) throw new Error(`micropatterns: filter ${filter}: use ${Object.keys(ENTRIES).join(', ')}`);
  const m = MAPPING_GLSL[mapping](filter, axes);
  const decl = (q) => m.varyings.map((v) => `${q} ${v};`).join('\n');
  return {
    vertexHead: `${decl('out')}\n${MODEL}`,
    vertexBody: m.vertex.replaceAll('mp_pos', 'transformed'),
    fragmentHead: `${decl('in')}\n${include}\nuniform float mp_scale;\n${RAY}\n${m.fragment}`,
    key: `${mapping}:${axes}:${filter}`,
  };
}

const _vp = new THREE.Vector4(), _p = new THREE.Vector3(), _m = new THREE.Matrix3(), _r = new THREE.Matrix3();

/**
 * Set `uniform.value` (a THREE.Matrix3) to the ray of `camera` in the renderer's current
 * viewport: d(gl_FragCoord) = value * (x, y, 1), the world ray through the pixel centre scaled to
 * view depth 1. Exact: computed here in double precision, a column per pixel step.
 * @param {THREE.WebGLRenderer} renderer
 * @param {THREE.Camera} camera
 * @param {{value: THREE.Matrix3}} uniform
 */
export function updateRay(renderer, camera, uniform) {
  renderer.getCurrentViewport(_vp);   // physical pixels, origin bottom left, as gl_FragCoord
  _r.setFromMatrix4(camera.matrixWorld);   // view to world, linear part (not transformDirection: it normalises)
  const ray = (x, y) => {   // the view-space point at NDC depth 0.5, scaled to depth 1, to world
    _p.set(2 * (x - _vp.x) / _vp.z - 1, 2 * (y - _vp.y) / _vp.w - 1, 0.5).applyMatrix4(camera.projectionMatrixInverse);
    return _p.multiplyScalar(-1 / _p.z).applyMatrix3(_r).clone();
  };
  const o = ray(0, 0), rx = ray(1, 0).sub(o), ry = ray(0, 1).sub(o);
  uniform.value.copy(_m.set(rx.x, ry.x, o.x, rx.y, ry.y, o.y, rx.z, ry.z, o.z));
}
