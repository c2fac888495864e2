// The page of `micropatterns bench --three` (src/micropatterns/bench/three.py): ms per frame of
// three's MeshStandardMaterial with and without the pattern, on the meshes of cfg, in turn.
import * as THREE from 'three';
import { loadMicroPattern } from '/bake/three/micropatterns-three.js';

const y_up = ([x, y, z]) => [x, z, -y];   // the library's z-up (x, y, z) is three's (x, z, -y)

// One mesh of cfg.meshes with its camera and one DirectionalLight from behind the eye.
function meshScene(m, aspect) {
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute('position', new THREE.Float32BufferAttribute(m.positions.flatMap(y_up), 3));
  geometry.setAttribute('normal', new THREE.Float32BufferAttribute(m.normals.flatMap(y_up), 3));
  geometry.setIndex(m.indices.flat());
  const mesh = new THREE.Mesh(geometry);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0, 0, 0);
  scene.add(mesh);
  const camera = new THREE.PerspectiveCamera(m.fovDeg, aspect, m.near, m.far);
  camera.position.set(...y_up(m.eye));
  camera.up.set(...y_up(m.up));
  camera.lookAt(...y_up(m.eye.map((e, i) => e + m.forward[i])));
  const sun = new THREE.DirectionalLight(0xffffff, 1.0);
  sun.position.copy(camera.position).add(new THREE.Vector3(...y_up(m.up)).multiplyScalar(0.5));
  sun.target.position.set(0, 0, 0);
  scene.add(sun, sun.target);
  return { scene, camera, mesh, geometry };
}

// A setting's material: three's own, with the pattern added (addTo) unless options is null.
function material(mp, setting, scale) {
  // One roughness for all: the shiny option folds its filtered roughness into it; a plain one costs the same.
  const base = new (setting.base === 'physical' ? THREE.MeshPhysicalMaterial : THREE.MeshStandardMaterial)(
    { roughness: 0.3, metalness: 0 });
  base.side = THREE.DoubleSide;
  return setting.options ? mp.addTo(base, { ...setting.options, scale }) : base;
}

// cfg: { width, height, rounds, warmup, scale, settings: [{ name, base, options }], meshes }.
// Returns { ms: { mesh: { setting: [ms per round] } }, covered: { mesh: { setting: share } }, renderer }.
window.mpBench = async (cfg) => {
  const canvas = document.createElement('canvas');
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: false, preserveDrawingBuffer: true });
  renderer.setPixelRatio(1);
  renderer.setSize(cfg.width, cfg.height, false);
  const mp = await loadMicroPattern('/bake/', renderer);
  const gl = renderer.getContext(), px = new Uint8Array(cfg.width * cfg.height * 4);
  const materials = cfg.settings.map((s) => material(mp, s, cfg.scale));
  const scenes = cfg.meshes.map((m) => meshScene(m, cfg.width / cfg.height));
  // One frame: draw, then read the whole canvas back, so that the draw has run.
  const frame = (s, i) => {
    s.mesh.material = materials[i];
    const t0 = performance.now();
    renderer.render(s.scene, s.camera);
    gl.readPixels(0, 0, cfg.width, cfg.height, gl.RGBA, gl.UNSIGNED_BYTE, px);
    return performance.now() - t0;
  };
  const perSetting = (f) => Object.fromEntries(cfg.settings.map((st, i) => [st.name, f(st, i)]));
  const ms = Object.fromEntries(cfg.meshes.map((m) => [m.name, perSetting(() => [])]));
  for (let r = 0; r < cfg.warmup + cfg.rounds; r++) {   // the first rounds compile and warm up, untimed
    scenes.forEach((s, j) => cfg.settings.forEach((st, i) => {
      const t = frame(s, i);
      if (r >= cfg.warmup) ms[cfg.meshes[j].name][st.name].push(t);
    }));
  }
  // The share of the canvas one more (untimed) frame of each setting covers (not the black background).
  const covered = Object.fromEntries(cfg.meshes.map((m, j) => [m.name, perSetting((st, i) => {
    frame(scenes[j], i);
    let n = 0;
    for (let k = 0; k < px.length; k += 4) n += (px[k] | px[k + 1] | px[k + 2]) ? 1 : 0;
    return n / (cfg.width * cfg.height);
  })]));
  const info = gl.getExtension('WEBGL_debug_renderer_info');
  const out = { ms, covered, renderer: gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER) };
  materials.forEach((m) => m.dispose());
  scenes.forEach((s) => s.geometry.dispose());
  mp.dispose();
  renderer.dispose();
  return out;
};
document.title = 'ready';
