// colour_pass.frag — "ours" (plane.frag MP_MODE 2, the diagonal colour filter, the probe
// mixture) in two passes, for the viewer's colour edits: a colour edit changes only the colour
// table, not the noise's moments, so the page keeps each pixel's floored probe moments in four
// float targets (MP_PASS 0, drawn while the page is idle) and a colour edit runs only the
// colour-table lookups on them (MP_PASS 1). The two passes draw the image of the one-pass
// frame: the same functions in the same order, the moments kept in float32.
//
// A slot k of a pixel (MP_SLOTS of them, one per target):
//   k < n probes: vec4(mean, var) of probe k (row by row, as mp_filtered_masked walks them),
//                 floored by the gradient floor, its variance clamped at 0;
//   k ≥ n:        MP_NO_PROBE (var.x < 0); a sky pixel has no probe in slot 0;
//   n > MP_SLOTS: slot 0 holds MP_MORE_PROBES and slot 1 the cell covariance (var.xy, cov)
//                 of the floor; MP_PASS 1 then walks the probes itself.
// So MP_PASS 1 reads a slot only where the one before it held a probe (a group of pixels of
// two probes, most of a perspective view's, reads three of the four targets).
// A plane seen in perspective gets at most 4 probes a pixel with the real-time estimator
// (probes 1, split 2 within SPLIT_MAX_PROBES = 4); more come from other settings or sheared
// footprints.
//
// A key edit (MP_PASS 2: a 2D map's key or a 1D map's stop): the frame is linear in the colour
// table, the table in the map and the map in each key's colour (keys bilinear, dabs blended over,
// stops interpolated or held: micropatterns.design.build), so a key's change Δc changes the
// frame by R·Δc, where R is MP_PASS 1 drawn on the table of that key's weight alone (its map
// with the key white, the other keys and the dabs black, the sky black). The page keeps R of
// every key (three keys a target, one a channel) and the frame of the map on screen, and draws
// a key edit as that frame plus R·Δc: one pass of two fetches a pixel instead of the lookups;
// the same image to float rounding (the test measures it).
//
// Defines: MP_PASS (0: the probes' moments, 1: their colours, 2: a key edit's frame), and
// plane.frag's MP_MODE 2 defines (MP_MIXTURE 1, MP_CORRELATED 0).

#include "scene.glsl"
#include "pattern.glsl"

#ifndef MP_PASS
#error "MP_PASS must be defined by the host (micropatterns.viewer.page)"
#endif
#if !MP_MIXTURE || MP_CORRELATED
#error "colour_pass.frag draws the mixture with the diagonal colour filter"
#endif

#define MP_SLOTS 4
#define MP_NO_PROBE vec4(0.0, 0.0, -1.0, 0.0)
#define MP_MORE_PROBES vec4(0.0, 0.0, -2.0, 0.0)

uniform vec3 mp_sky;          // linear RGB of sky pixels (micropatterns.render.SKY)

// A probe as kept: its variance clamped at 0 as the diagonal lookup takes it
// (mp_colour_of_moments), so that a kept variance is never negative.
vec4 mp_pack_probe(MpGauss g) { return vec4(g.mean, max(g.var, 0.0)); }

#if MP_PASS == 0
layout(location = 0) out vec4 mp_slot0;
layout(location = 1) out vec4 mp_slot1;
layout(location = 2) out vec4 mp_slot2;
layout(location = 3) out vec4 mp_slot3;

void main()
{
    vec2 uv, dx, dy;
    bool on_plane = mp_view_footprint(gl_FragCoord.xy, uv, dx, dy);
    bool on = on_plane && all(lessThan(gl_FragCoord.xy, mp_view_size));
    mp_slot0 = MP_NO_PROBE;
    mp_slot1 = MP_NO_PROBE;
    mp_slot2 = MP_NO_PROBE;
    mp_slot3 = MP_NO_PROBE;
    // As mp_filtered_masked: the first probe before the derivatives, in uniform control flow.
    MpProbeGrid G;
    MpGauss first;
    first.mean = vec2(0.0);
    vec2 grid = vec2(-1.0);
    if (on) {
        G = mp_probe_grid(uv, dx, dy, mp_probe_layout(dx, dy, mp_side, mp_probes, mp_max_aniso, mp_split));
        first = mp_texel_estimate(mp_probe_at(G, 0, 0), G.lod);
        grid = vec2(float(G.ns), float(G.nt));
    }
#if MP_GRADIENT
    vec2 gx, gy;
    mp_quad_derivatives(first.mean, grid, gx, gy);
#endif
    if (!on) return;
#if MP_GRADIENT
    MpGauss cell = mp_cell_covariance(gx, gy, G.ns, G.nt);
#endif
    int n = G.ns * G.nt;
    if (n > MP_SLOTS) {
        mp_slot0 = MP_MORE_PROBES;
#if MP_GRADIENT
        mp_slot1 = vec4(cell.var, cell.cov, 0.0);
#endif
        return;
    }
    vec4 slot[MP_SLOTS];
    slot[1] = MP_NO_PROBE;
    slot[2] = MP_NO_PROBE;
    slot[3] = MP_NO_PROBE;
#if MP_GRADIENT
    slot[0] = mp_pack_probe(mp_floor_gauss(first, cell));
#else
    slot[0] = mp_pack_probe(first);
#endif
    int is = 0, it = 0;
    for (int k = 1; k < n; ++k) {   // counted: see mp_probe_next
        mp_probe_next(G, is, it);
        MpGauss g = mp_texel_estimate(mp_probe_at(G, is, it), G.lod);
#if MP_GRADIENT
        g = mp_floor_gauss(g, cell);
#endif
        slot[k] = mp_pack_probe(g);
    }
    mp_slot0 = slot[0];
    mp_slot1 = slot[1];
    mp_slot2 = slot[2];
    mp_slot3 = slot[3];
}

#elif MP_PASS == 2
uniform sampler2D mp_frame_kept;    // MP_PASS 1's frame of the map on screen
uniform sampler2D mp_key_response;  // MP_PASS 1 on three keys' weight tables, one a channel
uniform vec3 mp_key_pick;           // the edited key's channel (one-hot: the dot is exact)
uniform vec3 mp_key_delta;          // its new colour minus its old one, linear RGB

out vec4 mp_frag;

void main()
{
    ivec2 p = ivec2(gl_FragCoord.xy);
    float r = dot(texelFetch(mp_key_response, p, 0).rgb, mp_key_pick);
    mp_frag = vec4(texelFetch(mp_frame_kept, p, 0).rgb + r * mp_key_delta, 1.0);
}

#else
uniform sampler2D mp_probe_slot0;   // the targets of MP_PASS 0, read texel for texel
uniform sampler2D mp_probe_slot1;
uniform sampler2D mp_probe_slot2;
uniform sampler2D mp_probe_slot3;

out vec4 mp_frag;

// mp_slot_colour — the colour of one kept probe (S(μ, diag σ²), as mp_colour_of_moments).
vec3 mp_slot_colour(vec4 s)
{
    MpGauss g;
    g.mean = s.xy;
    g.var = s.zw;
    g.cov = 0.0;
    return mp_colour_of_moments(g);
}

// mp_walk_probes — more probes than slots: the estimate of mp_filtered_masked, floored by the
// cell covariance kept in slot 1.
vec3 mp_walk_probes(vec4 cell_slot)
{
    vec2 uv, dx, dy;
    mp_view_footprint(gl_FragCoord.xy, uv, dx, dy);
    MpProbeGrid G = mp_probe_grid(uv, dx, dy, mp_probe_layout(dx, dy, mp_side, mp_probes, mp_max_aniso, mp_split));
    MpGauss cell;
    cell.mean = vec2(0.0);
    cell.var = cell_slot.xy;
    cell.cov = cell_slot.z;
    vec3 sum = vec3(0.0);
    int is = 0, it = 0;
    for (int n = G.ns * G.nt; n > 0; --n) {   // counted: see mp_probe_next
        MpGauss g = mp_texel_estimate(mp_probe_at(G, is, it), G.lod);
#if MP_GRADIENT
        g = mp_floor_gauss(g, cell);
#endif
        sum += mp_colour_of_moments(g);
        mp_probe_next(G, is, it);
    }
    return sum / float(G.ns * G.nt);
}

void main()
{
    ivec2 p = ivec2(gl_FragCoord.xy);
    vec4 s = texelFetch(mp_probe_slot0, p, 0);
    if (s.z == MP_MORE_PROBES.z) {
        mp_frag = vec4(mp_walk_probes(texelFetch(mp_probe_slot1, p, 0)), 1.0);
        return;
    }
    if (s.z < 0.0) {
        mp_frag = vec4(mp_sky, 1.0);
        return;
    }
    // The sum in the probes' order, as the one-pass frame adds them.
    vec3 sum = mp_slot_colour(s);
    float n = 1.0;
    s = texelFetch(mp_probe_slot1, p, 0);
    if (s.z >= 0.0) {
        sum += mp_slot_colour(s);
        n += 1.0;
        s = texelFetch(mp_probe_slot2, p, 0);
        if (s.z >= 0.0) {
            sum += mp_slot_colour(s);
            n += 1.0;
            s = texelFetch(mp_probe_slot3, p, 0);
            if (s.z >= 0.0) {
                sum += mp_slot_colour(s);
                n += 1.0;
            }
        }
    }
    mp_frag = vec4(sum / n, 1.0);
}
#endif
