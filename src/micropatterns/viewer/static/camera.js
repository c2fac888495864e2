// micropatterns viewer: the camera, an orbit around a point of the plane. Its basis mirrors
// micropatterns.scene.Camera.basis (a test compares them for every preset); the view uniforms
// are those of scene.glsl's perspective view.

import { $, S } from "./state.js";

/**
 * The camera's forward, right and up vectors (micropatterns.scene.Camera.basis): yaw 0 looks
 * along +y, pitch below the horizon.
 * Mirrors micropatterns.scene.Camera.basis: yaw 0 looks along +y, pitch below the horizon.
 * @param {number} pitch
 * @param {number} yaw
 * @returns {{f: number[], r: number[], u: number[]}}
 */
export function basis(pitch, yaw) {
  const h = [Math.sin(yaw), Math.cos(yaw), 0];
  const cp = Math.cos(pitch), sp = Math.sin(pitch);
  const f = [cp * h[0], cp * h[1], -sp];
  const r = [Math.cos(yaw), -Math.sin(yaw), 0];
  const u = [r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2], r[0] * f[1] - r[1] * f[0]];
  return { f, r, u };
}

/** The camera's position. @returns {number[]} */
export function eye() {
  const c = S.cam;
  const { f } = basis(c.pitch, c.yaw);
  return [c.tx - c.dist * f[0], c.ty - c.dist * f[1], -c.dist * f[2]];
}

/**
 * Put the camera at the preset `name` of the config (eye, pitch, yaw, fov), as an orbit
 * around the point it looks at on the plane.
 * A preset (eye, pitch, yaw, fov) as an orbit around the point it looks at on the plane.
 * @param {string} name
 */
export function setCamera(name) {
  const p = S.config.cameras[name];
  const { f } = basis(p.pitch, p.yaw);
  const t = p.eye[2] / -f[2];
  S.cam = { tx: p.eye[0] + t * f[0], ty: p.eye[1] + t * f[1], dist: t, pitch: p.pitch, yaw: p.yaw, fov: p.fov_y };
}

/**
 * The view uniforms (mp_view_*) of a `w` × `h` frame.
 * @param {number} w
 * @param {number} h
 * @returns {object}
 */
export function viewUniforms(w, h) {
  const c = S.cam;
  const { f, r, u } = basis(c.pitch, c.yaw);
  return {
    mp_view_kind: 0,
    mp_view_size: [w, h],
    mp_view_eye: eye(),
    mp_view_forward: f, mp_view_right: r, mp_view_up: u,
    mp_view_tan_half: Math.tan(c.fov / 2),
    mp_view_scale: S.scale,
    mp_view_far: S.config.far,
    mp_view_footprint_texels: 0,
  };
}

function worldPerPixel() {
  return 2 * S.cam.dist * Math.tan(S.cam.fov / 2) / $("view").height;
}

/** Move the orbit's centre by a drag of `dx`, `dy` canvas pixels. */
export function pan(dx, dy) {
  const { r } = basis(S.cam.pitch, S.cam.yaw);
  const g = [Math.sin(S.cam.yaw), Math.cos(S.cam.yaw)];   // ground direction of the view
  const k = worldPerPixel();
  const along = k / Math.max(Math.sin(S.cam.pitch), 0.05);
  S.cam.tx += -dx * k * r[0] + dy * along * g[0];
  S.cam.ty += -dx * k * r[1] + dy * along * g[1];
}

/** Turn the camera by a drag of `dx`, `dy` canvas pixels. */
export function orbit(dx, dy) {
  S.cam.yaw -= dx * 0.006;
  S.cam.pitch = Math.min(Math.PI / 2, Math.max(0.005, S.cam.pitch + dy * 0.004));
}

/** Scale the distance to the orbit's centre by `factor`. @param {number} factor */
export function zoom(factor) {
  S.cam.dist = Math.min(500, Math.max(1e-3, S.cam.dist * factor));
}
