// mp-webgpu.js — one loaded bake as a pattern for three's WebGPURenderer, as TSL nodes.
// Written by `micropatterns bake` (micropatterns.export.three) into DIR/three/; do not edit.
//
// Why not the WGSL include itself: micropatterns.wgsl declares its textures at module scope
// (@group(0) @binding(i)), and three numbers its own bindings, so a snippet's bindings collide
// with three's or are missing from its pipeline layout. TSL's wgslFn does take texture_2d<f32>
// and sampler parameters (fed with texture(t) and sampler(t)): the bake writes
// micropatterns_params.wgsl (with --targets ...,wgsl), the same code with every resource a
// leading function parameter, and this module calls its entry points from a small wgslFn.
// Import map: 'three' -> three/build/three.webgpu.js (its TSL namespace is used; no 'three/tsl').

import * as THREE from 'three';
import { ENTRIES, MAPPINGS, TRIPLANAR, uvExpression } from './mp-glsl.js';
import { shinyMode } from './mp-shiny.js';
import { shinyInputs, shinyNodes, shinyWGSL } from './mp-webgpu-shiny.js';

// mp_three_hit: mp-glsl.js's, the pixel's ray meeting its triangle's plane (mp_ray_plane), with
// the ray D (scaled to depth 1) made from the fragment's position and the camera's matrices:
// D is affine in the pixel, so D one pixel right (down: WebGPU's rows) minus D is its
// derivative. The world position is a varying, and SwiftShader's differences of it are ~1 %
// off per pixel; it gives only the plane (normal and distance). Orthographic cameras and a
// plane seen edge-on take the quad differences (px, py: right and down, as the include's).
const HIT_WGSL = /* wgsl */ `struct MpHit { p: vec3<f32>, dpx: vec3<f32>, dpy: vec3<f32>, px: vec3<f32>, py: vec3<f32> }
fn mp_zup(v: vec3<f32>) -> vec3<f32> { return vec3<f32>(v.x, -v.z, v.y); }
fn mp_three_ray(coord: vec2<f32>, size: vec2<f32>, proj_inv: mat4x4<f32>, cam_world: mat4x4<f32>) -> vec3<f32> {
  let ndc = vec2<f32>(2.0 * coord.x / size.x - 1.0, 1.0 - 2.0 * coord.y / size.y);
  let v = proj_inv * vec4<f32>(ndc, 0.5, 1.0);
  let dv = v.xyz / v.w;
  return (cam_world * vec4<f32>(dv / -dv.z, 0.0)).xyz;
}
fn mp_three_hit(world: vec3<f32>, eye: vec3<f32>, coord: vec2<f32>, size: vec2<f32>, proj_inv: mat4x4<f32>, cam_world: mat4x4<f32>, ortho: f32) -> MpHit {
  let px = dpdx(world);
  let py = dpdy(world);
  let d = mp_three_ray(coord, size, proj_inv, cam_world);
  let ddx = mp_three_ray(coord + vec2<f32>(1.0, 0.0), size, proj_inv, cam_world) - d;
  let ddy = mp_three_ray(coord + vec2<f32>(0.0, 1.0), size, proj_inv, cam_world) - d;
  var h = MpHit(world, px, py, px, py);
  var p: vec3<f32>;
  var dpx: vec3<f32>;
  var dpy: vec3<f32>;
  if (ortho < 0.5 && mp_ray_plane(eye, d, ddx, ddy, cross(px, py), world, &p, &dpx, &dpy)) {
    h.p = p;
    h.dpx = dpx;
    h.dpy = dpy;
  }
  return h;
}`;

// uvExpression(axes) in WGSL, of the vector `v`.
const uvAt = (axes, v) => uvExpression(axes).replace(/^vec2/, 'vec2<f32>').replaceAll('p.', `${v}.`);

// The wgslFn of one mapping: the hit, then the include's lookup (`names`: its resource
// arguments) as mp-glsl.js's mp_three() of that mapping.
function nodeWGSL(resources, how, names) {
  const look = (uv, dx, dy) => (how.filter === 'unfiltered' ? `${ENTRIES.unfiltered}(${names}, ${uv})`
    : `${ENTRIES[how.filter]}(${names}, ${uv}, ${dx}, ${dy})`);
  const at = (v) => uvAt(how.axes, v);
  const body = {
    world: () => `return ${look(`scale * ${at('h.p')}`, `scale * ${at('h.dpx')}`, `scale * ${at('h.dpy')}`)};`,
    uv: () => `let ux = dpdx(mesh_uv);
  let uy = dpdy(mesh_uv);
  return ${look('scale * (mesh_uv + mp_uv_delta(h.p - world, h.px, h.py, ux, uy))',
                'scale * mp_uv_delta(h.dpx, h.px, h.py, ux, uy)', 'scale * mp_uv_delta(h.dpy, h.px, h.py, ux, uy)')};`,
    triplanar: () => {
      if (!TRIPLANAR[how.filter]) throw new Error(`micropatterns: triplanar mapping with filter ${how.filter}: use filtered or naive`);
      return `return ${TRIPLANAR[how.filter]}(${names}, mp_zup(h.p), mp_zup(h.dpx), mp_zup(h.dpy), mp_zup(normalize(normal)), scale);`;
    },
  }[how.mapping]();
  return /* wgsl */ `fn mp_three_node(world: vec3<f32>, normal: vec3<f32>, mesh_uv: vec2<f32>, eye: vec3<f32>, coord: vec2<f32>, size: vec2<f32>, proj_inv: mat4x4<f32>, cam_world: mat4x4<f32>, ortho: f32, scale: f32, ${resources}) -> vec3<f32> {
  let h = mp_three_hit(world, eye, coord, size, proj_inv, cam_world, ortho);
  ${body}
}`;
}

/**
 * A pattern for WebGPURenderer over a loaded bake (loadMicroPattern returns it): TSL colour
 * nodes (linear RGB; three encodes them for renderer.outputColorSpace) and node materials.
 * @param {object} bake - { manifest, include (micropatterns_params.wgsl), textures, file, slopes
 *   (the slope pair's textures, mp-shiny.js's readSlopes, or null) }.
 * @param {object} defaults - { scale, axes, filter, mapping } (no defines: the WGSL holds the
 *   bake's estimator).
 * @returns {object} { manifest, include, textures, uniforms: { mp_scale }, colorNode,
 *   colorNodeFor(options), shinyNodesFor(options), material(options), dispose() }
 */
export function webgpuPattern({ manifest, include, textures, file, slopes }, defaults) {
  const TSL = THREE.TSL;
  const nodes = { mp_moments: TSL.texture(textures.moments), mp_table: TSL.texture(textures.table) };
  nodes.mp_covariance = textures.covariance ? TSL.texture(textures.covariance) : nodes.mp_moments;   // read only when correlated
  for (const [name, t] of Object.entries(slopes ?? {})) nodes[`mp_${name}`] = TSL.texture(t);
  // The resource parameters of the include's function `fn`, as it declares them (mp_<name>_t,
  // mp_<name>_s, ...): { resources (declarations), names (the call's arguments), args (nodes) }.
  const bind = (fn) => {
    const sig = include.match(new RegExp(`^fn ${fn}\\((.*)\\)(?: ->|\\s*\\{)`, 'm'));
    const resources = sig && sig[1].split(',').map((s) => s.trim()).filter((s) => /:\s*(texture_2d<f32>|sampler)$/.test(s));
    if (!resources?.length) throw new Error(`micropatterns: ${file} has no ${fn} with texture parameters`);
    const args = {};
    for (const p of resources) {
      const name = p.split(':')[0].trim(), m = name.match(/^(\w+)_([ts])$/);
      if (!m || !nodes[m[1]]) throw new Error(`micropatterns: ${file} takes ${name}, which this module does not know`);
      args[name] = m[2] === 't' ? nodes[m[1]] : TSL.sampler(nodes[m[1]]);
    }
    return { resources: resources.join(', '), names: resources.map((p) => p.split(':')[0].trim()).join(', '), args };
  };
  const colour = bind('mp_filtered_grad');
  const lib = [TSL.wgsl(include), TSL.wgsl(HIT_WGSL)];
  const mpScale = TSL.uniform(defaults.scale ?? 1);
  const ortho = TSL.uniform(0).onRenderUpdate(({ camera }) => (camera?.isOrthographicCamera ? 1 : 0));
  const made = new Set();

  /**
   * The pattern's colour node for `options` ({ mapping, scale, axes, filter }).
   * @returns {object} a TSL vec3 node (linear RGB)
   */
  function colorNodeFor(options = {}) {
    const how = { mapping: 'world', axes: 'x,-z', filter: 'filtered', ...defaults, ...options };
    if (options.shiny !== undefined)
      throw new Error("micropatterns: shiny is the material's normal and roughness, not its colour: "
                      + 'use material({ lit: true, shiny }) or shinyNodesFor(options)');
    if (!MAPPINGS.includes(how.mapping)) throw new Error(`micropatterns: mapping ${how.mapping}: use ${MAPPINGS.join(', ')}`);
    if (!ENTRIES[how.filter]) throw new Error(`micropatterns: filter ${how.filter}: use ${Object.keys(ENTRIES).join(', ')}`);
    const fn = TSL.wgslFn(nodeWGSL(colour.resources, how, colour.names), lib);
    return fn({ normal: TSL.normalWorldGeometry, mesh_uv: TSL.uv(), ...view(options), ...colour.args });
  }

  // The inputs of mp_three_hit (and the scale) that every wgslFn here takes.
  const view = (options) => ({
    world: TSL.positionWorld, eye: TSL.cameraPosition, coord: TSL.viewportCoordinate, size: TSL.viewportSize,
    proj_inv: TSL.cameraProjectionMatrixInverse, cam_world: TSL.cameraWorldMatrix, ortho,
    scale: options.scale === undefined ? mpScale : TSL.uniform(options.scale),
  });

  /**
   * The shiny pattern's normalNode and roughnessNode (a bake with a slope pair, any mapping) for
   * a MeshStandardNodeMaterial of your own, and with `physical: true` the anisotropic lobe's
   * anisotropyNode for a MeshPhysicalNodeMaterial: Object.assign(material, nodes).
   * @param {object} [options] - { shiny: true|'filtered'|'mean'|'unfiltered' (default true),
   *   physical: false, mapping, scale, axes }.
   * @returns {{normalNode: object, roughnessNode: object, anisotropyNode?: object}} view space;
   *   from the material's roughness
   */
  function shinyNodesFor(options = {}) {
    const how = { mapping: 'world', axes: 'x,-z', ...defaults, shiny: true, physical: false, ...options };
    const mode = shinyMode(how.shiny, how, manifest);
    if (!mode) throw new Error('micropatterns: shinyNodesFor with shiny false: leave normalNode and roughnessNode unset');
    const slope = bind('mp_filtered_slopes');
    const physical = !!how.physical && mode === 'filtered';   // 'mean' and 'unfiltered' have no lobe
    const fn = TSL.wgslFn(shinyWGSL(mode, { ...how, physical }, slope.resources, slope.names, (v) => uvAt(how.axes, v)), lib);
    return shinyNodes(fn({ ...view(options), ...shinyInputs(), ...slope.args }), physical, mode);
  }

  /**
   * A new MeshBasicNodeMaterial (or, lit, MeshStandardNodeMaterial; with physical,
   * MeshPhysicalNodeMaterial) with the pattern as its colour, over the pattern's textures (each
   * call a new one, one upload).
   * @param {object} [options] - colorNodeFor's options and { lit: false, shiny (lit only: the
   *   filtered normal and roughness, shinyNodesFor; the base roughness is material.roughness, 1),
   *   physical (shiny's anisotropic lobe) }.
   */
  function material({ lit = false, shiny = defaults.shiny, physical = false, ...options } = {}) {
    const shinyOn = shiny !== undefined && shiny !== false;
    if (shinyOn && !lit)
      throw new Error("micropatterns: shiny on an unlit material: it needs three's GGX, use material({ lit: true, shiny })");
    if (physical && !shinyOn)
      throw new Error('micropatterns: physical is the shiny anisotropic lobe: use material({ lit: true, shiny: true, physical: true })');
    const Lit = physical ? THREE.MeshPhysicalNodeMaterial : THREE.MeshStandardNodeMaterial;
    const mat = lit ? new Lit({ roughness: 1, metalness: 0 }) : new THREE.MeshBasicNodeMaterial();
    mat.name = `micropatterns ${options.mapping ?? defaults.mapping ?? 'world'}`;
    if (shinyOn) Object.assign(mat, shinyNodesFor({ ...options, shiny, physical }));
    mat.colorNode = colorNodeFor(options);
    made.add(mat);
    return mat;
  }

  let colorNode = null;
  return {
    manifest, include, textures, uniforms: { mp_scale: mpScale }, colorNodeFor, shinyNodesFor, material,
    /** The default colour node (the pattern's options; made on first use). */
    get colorNode() { return (colorNode ??= colorNodeFor()); },
    dispose() {
      for (const m of made) m.dispose();
      for (const t of [...Object.values(textures), ...Object.values(slopes ?? {})]) t.dispose();
    },
  };
}
