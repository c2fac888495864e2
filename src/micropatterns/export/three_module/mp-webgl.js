// mp-webgl.js — one loaded bake as a pattern for WebGLRenderer: any number of materials and
// mappings over the same textures. Written by `micropatterns bake` into DIR/three/; do not edit.
//
// Why every material is three's own (MeshBasicMaterial, or the one you pass to addTo): three's
// shader chunks then do what a ShaderMaterial does not: encode for renderer.outputColorSpace
// (and write linear RGB into a render target, so EffectComposer + OutputPass encode once), tone
// mapping, fog, lights and shadows. The pattern is the diffuse colour (map_fragment); the
// textures and their uniforms are shared, so a floor and a wall hold them once on the GPU.

import * as THREE from 'three';
import { mappingGLSL, updateRay } from './mp-glsl.js';
import { addShiny, prepareShiny, shinyMode } from './mp-shiny.js';

/**
 * A pattern for WebGLRenderer over a loaded bake (loadMicroPattern returns it).
 * @param {object} bake - { manifest, include, textures } (mp-bake.js).
 * @param {object} defaults - { scale, axes, filter, mapping, defines }: the pattern's defaults,
 *   which each material's options override (defines are the pattern's only: one estimator).
 * @returns {object} { manifest, include, textures, uniforms, defines, material(options),
 *   addTo(material, options), chunk, rayUniform(), dispose() }
 */
export function webglPattern({ manifest, include, textures, slopes }, defaults) {
  const { defines = {}, ...look } = defaults;
  const uniforms = {
    mp_moments: { value: textures.moments },
    mp_table: { value: textures.table },
    mp_covariance: { value: textures.covariance ?? textures.moments },   // declared by the include; read only when correlated
    mp_scale: { value: look.scale ?? 1 },
    ...(slopes && { mp_slope_moments: { value: slopes.slope_moments }, mp_slope_covariance: { value: slopes.slope_covariance } }),
  };
  const made = new Set();   // the materials this pattern made (disposed with it)

  /**
   * Add the pattern to a built-in material (MeshStandardMaterial, MeshBasicMaterial, ...): it
   * multiplies the diffuse colour, whose colour management, lighting and fog stay three's.
   * @param {THREE.Material} target
   * @param {object} [options] - { mapping: 'world'|'uv'|'triplanar', scale, axes (world only),
   *   shiny (a bake with a slope pair, any mapping: the filtered normal and roughness, mp-shiny.js) }.
   * @returns {THREE.Material} target
   */
  function addTo(target, options = {}) {
    const how = { ...look, ...options };
    const glsl = mappingGLSL(include, how);
    const shiny = shinyMode(how.shiny, how, manifest);
    if (shiny) prepareShiny(target, shiny);
    // Each material its own scale (when it names one) and its own ray (set before each draw).
    const own = {
      mp_scale: options.scale === undefined ? uniforms.mp_scale : { value: options.scale },
      mp_ray: { value: new THREE.Matrix3().set(0, 0, 0, 0, 0, 0, 0, 0, 0) },
    };
    const before = target.onBeforeCompile, render = target.onBeforeRender;
    target.onBeforeCompile = (shader, r) => {
      before?.call(target, shader, r);
      Object.assign(shader.uniforms, uniforms, own);
      shader.defines = { ...shader.defines, ...defines };
      shader.vertexShader = shader.vertexShader
        .replace('void main() {', `${glsl.vertexHead}\nvoid main() {`)
        .replace('#include <project_vertex>', `#include <project_vertex>\n  ${glsl.vertexBody}`);
      shader.fragmentShader = shader.fragmentShader
        .replace('void main() {', `${glsl.fragmentHead}\nvoid main() {\n  vec3 mp_colour = mp_three();`)
        .replace('#include <map_fragment>', '#include <map_fragment>\n  diffuseColor.rgb *= mp_colour;');
      if (shiny) addShiny(shader, target, shiny, how);
    };
    target.onBeforeRender = function (renderer, scene, camera, ...rest) {
      render.call(this, renderer, scene, camera, ...rest);
      updateRay(renderer, camera, own.mp_ray);
    };
    // Not the program of the same material without the pattern, nor of another mapping.
    const key = `micropatterns:${manifest.format}:${glsl.key}:${shiny}:${JSON.stringify(defines)}`;
    target.customProgramCacheKey = () => key;
    target.needsUpdate = true;
    return target;
  }

  /**
   * A new material with the pattern, over the pattern's textures (each call a new one: any
   * number of materials and mappings, one upload): unlit (MeshBasicMaterial, the colour of
   * `render --bake`), or lit (MeshStandardMaterial, rough and not metallic: three's lights and shadows).
   * @param {object} [options] - addTo's options and { lit: false }.
   * @returns {THREE.Material}
   */
  function material({ lit = false, ...options } = {}) {
    const base = lit ? new THREE.MeshStandardMaterial({ roughness: 1, metalness: 0 }) : new THREE.MeshBasicMaterial();
    base.name = `micropatterns ${options.mapping ?? look.mapping ?? 'world'}`;
    made.add(base);
    return addTo(base, options);
  }

  const chunk = mappingGLSL(include, look).fragmentHead;
  return {
    manifest, include, textures, uniforms, defines, addTo, material,
    /** Global-scope GLSL for your own fragment shader (the default mapping's mp_three(); it reads
     * the varying mp_world, uniforms mp_scale and mp_ray: give your material rayUniform()). */
    chunk,
    /** A ray uniform for your own ShaderMaterial: { uniform, update(renderer, camera) }, update
     * from its onBeforeRender. Without it, the chunk falls back to quad differences. */
    rayUniform() {
      const uniform = { value: new THREE.Matrix3().set(0, 0, 0, 0, 0, 0, 0, 0, 0) };
      return { uniform, update: (renderer, camera) => updateRay(renderer, camera, uniform) };
    },
    dispose() {
      for (const m of made) m.dispose();
      for (const t of [...Object.values(textures), ...Object.values(slopes ?? {})]) t.dispose();
    },
  };
}
