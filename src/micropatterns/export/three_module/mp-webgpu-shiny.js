// mp-webgpu-shiny.js — a shiny pattern's filtered normal and roughness on WebGPURenderer: the
// `shiny` option of material / shinyNodesFor (mp-webgpu.js), as TSL normalNode and
// roughnessNode of a MeshStandardNodeMaterial, plus anisotropyNode on a MeshPhysicalNodeMaterial
// (`physical: true`). Written by `micropatterns bake` (micropatterns.export.three) into
// DIR/three/; do not edit.
//
// The same per-pixel values as mp-shiny.js's mp_three_shiny on WebGLRenderer, in every mapping:
// one wgslFn (the pixel's ray meeting its triangle, the params include's mp_filtered_slopes over
// the slope textures, the mapping's tangent frame about the geometry's view normal, then the
// tilted normal and the lobe from the material's roughness: materialRoughness, roughness times
// roughnessMap, as roughnessFactor on WebGL) returns the view-space normal, the frame about it
// and the roughness with the anisotropy vector in that frame.
// Why the geometry's normal (normalViewGeometry, flipped on a back face) and not normalView:
// three builds normalNode in its NORMAL pass, where normalView is the geometry's normal; anywhere
// else normalView IS the normalNode, so the function, which roughnessNode reads too, must not take it.
// Why anisotropyNode also sets TBNViewMatrix: three turns anisotropyNode (strength and direction
// in TBNViewMatrix's tangent and bitangent) into the lobe's axes, and its TBN comes from the
// mesh's tangents or uv (none on a triplanar rock; not orthonormal about a tilted normal). As
// WebGL's tbn in mp-shiny.js, it is set to the slope frame about the shading normal first.

import * as THREE from 'three';
import { axisOf, SHINY_CELLS } from './mp-shiny.js';

// WGSL vec3 of one world axis ('x', '-z', ...).
const axisWGSL = (a) => `vec3<f32>(${axisOf(a).map((c) => c.toFixed(1)).join(', ')})`;

// The slopes of one footprint: the point's ('unfiltered', no covariance) or the footprint's.
function slopesAt(mode, names, uv, dx, dy, mean, cov) {
  return mode === 'unfiltered' ? `${mean} = mp_slope_texel_estimate(${names}, ${uv}, 0.0).mean;`
    : `mp_filtered_slopes(${names}, ${uv}, ${dx}, ${dy}, &${mean}, &${cov});`;
}

// Per mapping, WGSL that sets mean, cov (the footprint's slope statistics) and t, b (the frame,
// view space, unit, about the geometry's view normal n): mp-shiny.js's SLOPE_GLSL, with WebGPU's
// rows down in both the quad differences (h.px, h.py) and the uv's (ux, uy), so the frame's
// handedness (the sign of det) is the same.
const SLOPE_WGSL = {
  world: (mode, names, at, axes) => {
    const [u, v] = String(axes).split(',').map((s) => s.trim());
    return `${slopesAt(mode, names, `scale * ${at('h.p')}`, `scale * ${at('h.dpx')}`, `scale * ${at('h.dpy')}`, 'mean', 'cov')}
  var t = normalize((view * vec4<f32>(${axisWGSL(u)}, 0.0)).xyz);
  var b = normalize((view * vec4<f32>(${axisWGSL(v)}, 0.0)).xyz);`;
  },
  uv: (mode, names) => `let ux = dpdx(mesh_uv);
  let uy = dpdy(mesh_uv);
  ${slopesAt(mode, names, 'scale * (mesh_uv + mp_uv_delta(h.p - world, h.px, h.py, ux, uy))',
             'scale * mp_uv_delta(h.dpx, h.px, h.py, ux, uy)', 'scale * mp_uv_delta(h.dpy, h.px, h.py, ux, uy)', 'mean', 'cov')}
  var det = ux.x * uy.y - ux.y * uy.x;
  var du = uy.y * h.px - ux.y * h.py;
  var dv = ux.x * h.py - uy.x * h.px;
  if (abs(det) <= 1e-12 * (dot(ux, ux) + dot(uy, uy))) {   // uv degenerate here: any frame
    du = select(vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(1.0, 0.0, 0.0), abs(n.x) < 0.9);
    dv = cross(n, du);
    det = 1.0;
  } else {
    du = (view * vec4<f32>(du, 0.0)).xyz;
    dv = (view * vec4<f32>(dv, 0.0)).xyz;
  }
  var t = normalize(du - n * dot(n, du)) * sign(det);
  var b = dv - n * dot(n, dv) - t * dot(t, dv);
  b = normalize(b) * sign(det);`,
  // mp-shiny.js's triplanar: each projection's slope along its axes, blended by the weights of
  // the geometry's world normal; a projection of weight 0 is skipped (no fetch).
  triplanar: (mode, names) => `let p = mp_zup(h.p);
  let qx = mp_zup(h.dpx);
  let qy = mp_zup(h.dpy);
  var w = mp_triplanar_weights(mp_zup(normalize(normal)));
  // The library's x, y, z in three's world ((x, y, z) -> (x, z, -y)), then view space.
  var axes = mat3x3<f32>((view * vec4<f32>(1.0, 0.0, 0.0, 0.0)).xyz, (view * vec4<f32>(0.0, 0.0, -1.0, 0.0)).xyz,
                         (view * vec4<f32>(0.0, 1.0, 0.0, 0.0)).xyz);
  var s = vec3<f32>(0.0);
  var c = mat3x3<f32>(vec3<f32>(0.0), vec3<f32>(0.0), vec3<f32>(0.0));
  let heavy = select(select(2, 1, w.y >= w.z), 0, w.x >= w.y && w.x >= w.z);
  var t = vec3<f32>(0.0);
  for (var i = 0; i < 3; i++) {
    var a = axes[select(0, 1, i == 0)];   // mp_triplanar_project's (u, v) axes
    var e = axes[select(2, 1, i == 2)];
    a -= n * dot(n, a);
    e -= n * dot(n, e);
    if (i == heavy) { t = a; }
    if (w[i] > 0.0) {
      var m = vec2<f32>(0.0);
      var k = vec3<f32>(0.0);
      ${slopesAt(mode, names, 'scale * mp_triplanar_project(p, i)', 'scale * mp_triplanar_project(qx, i)',
                 'scale * mp_triplanar_project(qy, i)', 'm', 'k')}
      let S = mat3x3<f32>(a, e, vec3<f32>(0.0));
      s += w[i] * (S * vec3<f32>(m, 0.0));
      c += (w[i] * w[i]) * (S * mat3x3<f32>(k.x, k.z, 0.0, k.z, k.y, 0.0, 0.0, 0.0, 0.0) * transpose(S));
    }
  }
  t = normalize(t);
  let b = cross(n, t);
  mean = vec2<f32>(dot(s, t), dot(s, b));
  cov = vec3<f32>(dot(t, c * t), dot(b, c * b), dot(t, c * b));`,
};

/**
 * The wgslFn source of one shiny mode and mapping: mat4x4(shading normal, its frame's tangent
 * and bitangent (view space), vec4(perceptual roughness, anisotropy vector in that frame)), and
 * in the four w, the footprint's uniform slope spread in that frame ('filtered': mp_cell_spread).
 * @param {string} mode - One of mp-shiny.js's SHINY.
 * @param {object} how - { mapping, axes, physical }: physical, the anisotropic lobe ('filtered' only).
 * @param {string} resources - The slope pair's parameters, as the include declares them.
 * @param {string} names - Their names, the call's arguments.
 * @param {function(string): string} at - The world mapping's uv (WGSL, unscaled) of a world point or vector.
 * @returns {string}
 */
export function shinyWGSL(mode, how, resources, names, at) {
  const lobe = mode !== 'filtered' ? 'let lobe = vec4<f32>(roughness, 0.0, 0.0, 0.0);'
    : how.physical ? `let a = mp_three_anisotropy(mp_ggx_anisotropic(cov, roughness));
  let lobe = vec4<f32>(a.x, a.y * cos(a.z), a.y * sin(a.z), 0.0);`
      : 'let lobe = vec4<f32>(mp_engine_roughness(mp_ggx_isotropic(cov, roughness)), 0.0, 0.0, 0.0);';
  return /* wgsl */ `fn mp_three_shiny(world: vec3<f32>, normal: vec3<f32>, n: vec3<f32>, mesh_uv: vec2<f32>, view: mat4x4<f32>, eye: vec3<f32>, coord: vec2<f32>, size: vec2<f32>, proj_inv: mat4x4<f32>, cam_world: mat4x4<f32>, ortho: f32, scale: f32, roughness: f32, ${resources}) -> mat4x4<f32> {
  let h = mp_three_hit(world, eye, coord, size, proj_inv, cam_world, ortho);
  var mean = vec2<f32>(0.0);
  var cov = vec3<f32>(0.0);
  ${SLOPE_WGSL[how.mapping](mode, names, at, how.axes)}
  // The slope (bx, by) is the height's change along t and b: the normal N - bx t - by b. Then
  // the frame about it (Gram-Schmidt, handedness kept), which three's anisotropic GGX assumes.
  let m = mat3x3<f32>(t, b, n) * vec3<f32>(-mean, 1.0);
  let ns = normalize(m);
  let ts = normalize(t - ns * dot(ns, t));
  let bs = normalize(b - ns * dot(ns, b) - ts * dot(ts, b));
  ${lobe}
  ${mode !== 'filtered' ? 'let d = vec4<f32>(0.0);' : `// mp-shiny.js's mp_cell_spread: the uniform spread's half-widths in that frame.
  // (Names of their own: the mapping's WGSL above declares c, e, s and w in this scope.)
  let spread_p = mat2x2<f32>(dot(t, ts), dot(t, bs), dot(b, ts), dot(b, bs)) * (1.0 / length(m));
  let spread_c = spread_p * mat2x2<f32>(cov.x, cov.z, cov.z, cov.y) * transpose(spread_p);
  let spread_a = mp_ggx_anisotropic(vec3<f32>(spread_c[0][0], spread_c[1][1], spread_c[0][1]), 0.0);
  let d = sqrt(1.5) * vec4<f32>(spread_a.x * spread_a.zw, spread_a.y * vec2<f32>(-spread_a.w, spread_a.z));`}
  return mat4x4<f32>(vec4<f32>(ns, d.x), vec4<f32>(ts, d.y), vec4<f32>(bs, d.z), vec4<f32>(lobe.xyz, d.w));
}`;
}

/**
 * The inputs of shinyWGSL's function that are not the view's (mp-webgpu.js's).
 * @returns {object} TSL nodes by parameter name
 */
export function shinyInputs() {
  const TSL = THREE.TSL;
  return { normal: TSL.normalWorldGeometry, n: TSL.normalViewGeometry.mul(TSL.faceDirection), mesh_uv: TSL.uv(),
           view: TSL.cameraViewMatrix, roughness: TSL.materialRoughness };
}

/**
 * normalNode, roughnessNode (and, physical, anisotropyNode) from a call of shinyWGSL's function.
 * @param {object} shiny - The TSL mat4 node of the call.
 * @param {boolean} physical - The anisotropic lobe (a MeshPhysicalNodeMaterial's).
 * @param {string} mode - One of mp-shiny.js's SHINY: 'filtered' also sets the lighting model.
 * @returns {{normalNode: object, roughnessNode: object, anisotropyNode?: object, setupLightingModel?: function}}
 */
export function shinyNodes(shiny, physical, mode) {
  const TSL = THREE.TSL;
  const nodes = { normalNode: shiny.element(0).xyz, roughnessNode: shiny.element(3).x };
  if (mode === 'filtered') nodes.setupLightingModel = cellsLighting(cellsRatio(physical, shiny));
  if (physical) {
    nodes.anisotropyNode = TSL.Fn(() => {
      TSL.TBNViewMatrix.assign(TSL.mat3(shiny.element(1).xyz, shiny.element(2).xyz, shiny.element(0).xyz));
      return shiny.element(3).yz;
    })();
  }
  return nodes;
}

// mp-shiny.js's FACET_GLSL on WebGPURenderer: the ratio of its cells' sum (SHINY_CELLS^2 cells
// of the footprint's uniform slope spread, each its own widened lobe and the visibility and
// irradiance cosine at its facet) to three's V * D at the filtered normal and widened alpha;
// three's TSL BRDF_GGX takes no V or D of its own, so the direct specular of each light is
// scaled by it. The cells are unrolled here (K^2 node trees; the shader gets them as written).
function cellsRatio(physical, shiny) {
  const TSL = THREE.TSL, K = SHINY_CELLS;
  const frame = TSL.mat3(shiny.element(1).xyz, shiny.element(2).xyz, shiny.element(0).xyz);
  const d1 = TSL.vec2(shiny.element(0).w, shiny.element(1).w), d2 = TSL.vec2(shiny.element(2).w, shiny.element(3).w);
  return TSL.Fn(([l]) => {
    const n = TSL.normalView, v = TSL.positionViewDirection, h = l.add(v).normalize();
    const alpha = TSL.roughness.max(0.045).pow2(), a0 = TSL.getRoughness({ roughness: TSL.materialRoughness }).pow2();
    const dotNL = n.dot(l).clamp(), dotNV = n.dot(v).clamp(), dotNH = n.dot(h).clamp(), a02 = a0.pow2();
    const own = TSL.vec2(d1.dot(d1), d2.dot(d2)).div(3 * K * K).toVar();
    const e = frame.mul(TSL.vec3(TSL.select(own.x.greaterThan(0.0), d1.normalize(), TSL.vec2(1.0, 0.0)), 0.0)).toVar();
    const w = (a) => a02.div(a.pow2()).oneMinus();
    const at = a02.add(own.x.mul(2.0)).sqrt(), ab = a02.add(own.y.mul(2.0)).sqrt(), a = a02.add(own.x).add(own.y).sqrt();
    let sum = TSL.float(0.0);
    for (let i = 0; i < K; i++) {
      for (let j = 0; j < K; j++) {
        const zx = (2 * i + 1) / K - 1, zy = (2 * j + 1) / K - 1;   // the cell's centre
        const c = frame.mul(TSL.vec3(d1.mul(-zx).sub(d2.mul(zy)), 1.0)).normalize().toVar(), nh = c.dot(h).clamp();
        let D, toward;
        if (physical) {
          const T = e.sub(c.mul(c.dot(e))).normalize(), B = c.cross(T);
          D = TSL.D_GGX_Anisotropic({ alphaT: at, alphaB: ab, dotNH: nh, dotTH: T.dot(h), dotBH: B.dot(h) });
          toward = T.mul(w(at).mul(T.dot(h))).add(B.mul(w(ab).mul(B.dot(h))));
        } else {
          D = TSL.D_GGX({ alpha: a, dotNH: nh });
          toward = h.sub(c.mul(nh)).mul(w(a));
        }
        const f = c.add(toward.div(nh.max(1e-4))).normalize(), fl = f.dot(l).clamp();
        sum = sum.add(D.mul(TSL.V_GGX_SmithCorrelated({ alpha: a0, dotNL: fl, dotNV: f.dot(v).clamp() }).mul(fl)));
      }
    }
    const alphaT = TSL.alphaT.max(alpha), T = TSL.anisotropyT, B = TSL.anisotropyB;
    const vd = physical ? TSL.V_GGX_SmithCorrelated_Anisotropic({ alphaT, alphaB: alpha, dotTV: T.dot(v), dotBV: B.dot(v),
      dotTL: T.dot(l), dotBL: B.dot(l), dotNV, dotNL }).mul(TSL.D_GGX_Anisotropic({ alphaT, alphaB: alpha, dotNH, dotTH: T.dot(h), dotBH: B.dot(h) }))
      : TSL.V_GGX_SmithCorrelated({ alpha, dotNL, dotNV }).mul(TSL.D_GGX({ alpha, dotNH }));
    return sum.div(K * K).div(dotNL.max(1e-6).mul(vd));
  });
}

// A material's setupLightingModel: its own model (Standard's or Physical's), whose direct light
// adds its specular scaled by ratio (cellsRatio).
function cellsLighting(ratio) {
  return function setupLightingModel(builder) {
    const model = Object.getPrototypeOf(this).setupLightingModel.call(this, builder), direct = model.direct.bind(model);
    model.direct = (input, b) => {
      const specular = THREE.TSL.vec3(0.0).toVar();
      direct({ ...input, reflectedLight: { ...input.reflectedLight, directSpecular: specular } }, b);
      input.reflectedLight.directSpecular.addAssign(specular.mul(ratio(input.lightDirection)));
    };
    return model;
  };
}
