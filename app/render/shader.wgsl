// BT Builder scene shader: instanced unit meshes lit by a sun (Lambert + Blinn-Phong) and hemisphere
// ambient, checkered floors, soft contact shading under objects, a highlight rim, and a background
// gradient. Kept within WebGL2 limits: one uniform block, per-instance vertex attributes, no storage.

const MAX_OCCLUDERS: u32 = 64u;

struct Globals {
    view_proj: mat4x4<f32>,
    inv_view_proj: mat4x4<f32>,
    light_view_proj: mat4x4<f32>,
    shadow: vec4<f32>,
    eye: vec4<f32>,
    sun_dir: vec4<f32>,
    sun_color: vec4<f32>,
    sky_ambient: vec4<f32>,
    ground_ambient: vec4<f32>,
    zenith: vec4<f32>,
    horizon: vec4<f32>,
    nadir: vec4<f32>,
    highlight: vec4<f32>,
    counts: vec4<f32>,
    occluders: array<vec4<f32>, 128>,
};

@group(0) @binding(0) var<uniform> g: Globals;
@group(0) @binding(1) var shadow_map: texture_depth_2d;
@group(0) @binding(2) var shadow_sampler: sampler_comparison;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) occlusion: f32,
    @location(3) m0: vec4<f32>,
    @location(4) m1: vec4<f32>,
    @location(5) m2: vec4<f32>,
    @location(6) m3: vec4<f32>,
    @location(7) n0: vec4<f32>,
    @location(8) n1: vec4<f32>,
    @location(9) n2: vec4<f32>,
    @location(10) color: vec4<f32>,
    @location(11) params: vec4<f32>,
    // x: object id for the id pass, y: pattern (0 plain, 1 stain).
    @location(12) extra: vec4<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
    @location(3) params: vec4<f32>,
    @location(4) occlusion: f32,
    // Position and sun direction in the unit mesh's frame, for the sun shadow inside cups.
    @location(5) local: vec3<f32>,
    @location(6) local_sun: vec3<f32>,
    // The pattern (0 plain, 1 stain).
    @location(7) pattern: f32,
};

const CUP_INNER: f32 = 0.92;

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    let model = mat4x4<f32>(v.m0, v.m1, v.m2, v.m3);
    let normal_m = mat3x3<f32>(v.n0.xyz, v.n1.xyz, v.n2.xyz);
    let world = model * vec4<f32>(v.position, 1.0);
    var out: VertexOut;
    out.clip = g.view_proj * world;
    out.world = world.xyz;
    out.normal = normal_m * v.normal;
    out.color = v.color;
    out.params = v.params;
    out.occlusion = v.occlusion;
    out.local = v.position;
    // The model's inverse linear part is the transpose of the normal matrix.
    out.local_sun = transpose(normal_m) * g.sun_dir.xyz;
    out.pattern = v.extra.y;
    return out;
}

// The depth-only pass that fills the sun's shadow map.
@vertex
fn vs_shadow(v: VertexIn) -> @builtin(position) vec4<f32> {
    let model = mat4x4<f32>(v.m0, v.m1, v.m2, v.m3);
    return g.light_view_proj * (model * vec4<f32>(v.position, 1.0));
}

// Fraction of sunlight reaching `p` (normal `n`) past the shadow casters: 3x3 filtered taps of the
// shadow map, sampled a little off the surface along the normal against acne.
fn sun_shadow(p: vec3<f32>, n: vec3<f32>) -> f32 {
    if (g.shadow.x < 0.5) {
        return 1.0;
    }
    let lp = g.light_view_proj * vec4<f32>(p + n * (1.5 * g.shadow.y), 1.0);
    let uv = vec2<f32>(0.5 * lp.x + 0.5, 0.5 - 0.5 * lp.y);
    if (any(uv < vec2<f32>(0.0)) || any(uv > vec2<f32>(1.0)) || lp.z < 0.0 || lp.z > 1.0) {
        return 1.0;
    }
    var lit = 0.0;
    for (var i = -1; i <= 1; i = i + 1) {
        for (var j = -1; j <= 1; j = j + 1) {
            let offset = vec2<f32>(f32(i), f32(j)) * g.shadow.z;
            lit = lit + textureSampleCompareLevel(shadow_map, shadow_sampler, uv + offset, lp.z);
        }
    }
    return lit / 9.0;
}

// Box-filtered checkerboard in tile units: 0 on one colour, 1 on the other, grey where it aliases.
fn checker(p: vec2<f32>, w: vec2<f32>) -> f32 {
    let a = abs(fract((p - 0.5 * w) * 0.5) - 0.5);
    let b = abs(fract((p + 0.5 * w) * 0.5) - 0.5);
    let i = 2.0 * (a - b) / w;
    return 0.5 - 0.5 * i.x * i.y;
}

// Fraction of ambient light left at upward-facing point `p` after the objects above it: each object's
// footprint blocks about a^2 / (a^2 + h^2 + (2d)^2) of the sky (a: footprint size, h: height of its bottom
// above p, d: distance outside its footprint), fading to exactly nothing a little way out.
fn contact(p: vec3<f32>, n: vec3<f32>) -> f32 {
    var keep = 1.0;
    if (n.z < 0.3 || g.counts.y <= 0.0) {
        return keep;
    }
    let count = min(u32(g.counts.x), MAX_OCCLUDERS);
    for (var i = 0u; i < count; i = i + 1u) {
        let lo = g.occluders[2u * i];
        let hi = g.occluders[2u * i + 1u];
        let h = lo.z - p.z;
        if (h < -0.004) {
            continue;
        }
        let h0 = max(h, 0.0);
        let centre = 0.5 * (lo.xy + hi.xy);
        let half = max(0.5 * (hi.xy - lo.xy), vec2<f32>(0.001));
        let radius = lo.w * min(half.x, half.y);
        let q = abs(p.xy - centre) - half + radius;
        let d = max(length(max(q, vec2<f32>(0.0))) + min(max(q.x, q.y), 0.0) - radius, 0.0);
        let a2 = half.x * half.y;
        let reach = 1.5 * sqrt(a2) + h0 + 0.05;
        let occ = a2 / (a2 + h0 * h0 + 4.0 * d * d) * (1.0 - smoothstep(0.0, reach, d));
        keep = keep * (1.0 - g.counts.y * occ);
    }
    return keep;
}

// Sun light reaching a point on a cup's inner wall or bottom: 1 where the ray towards the sun leaves
// through the opening, 0 where the wall is in the way (soft at the edge). 1 elsewhere on the cup.
fn cup_sun(p: vec3<f32>, l: vec3<f32>) -> f32 {
    if (length(p.xy) > CUP_INNER + 0.005 || p.z > 0.499) {
        return 1.0;
    }
    if (l.z <= 1e-4) {
        return 0.0;
    }
    let q = p.xy + l.xy * ((0.5 - p.z) / l.z);
    return 1.0 - smoothstep(CUP_INNER - 0.04, CUP_INNER + 0.02, length(q));
}

// A stable hash of a 2D point to 0..1 (no trigonometry, so it is the same on every backend).
fn hash12(p: vec2<f32>) -> f32 {
    var p3 = fract(vec3<f32>(p.x, p.y, p.x) * 0.1031);
    p3 = p3 + dot(p3, p3.yzx + 33.33);
    return fract((p3.x + p3.y) * p3.z);
}

// Smooth value noise, 0..1.
fn value_noise(p: vec2<f32>) -> f32 {
    let i = floor(p);
    let f = fract(p);
    let u = f * f * (3.0 - 2.0 * f);
    let a = hash12(i);
    let b = hash12(i + vec2<f32>(1.0, 0.0));
    let c = hash12(i + vec2<f32>(0.0, 1.0));
    let d = hash12(i + vec2<f32>(1.0, 1.0));
    return mix(mix(a, b, u.x), mix(c, d, u.x), u.y);
}

// Coverage (0..1) of a dried coffee stain at `q` on a unit disc: a ring where the liquid's edge dried,
// uneven along its length, and blotches of film inside it, with clean surface between them.
fn stain_coverage(q: vec2<f32>) -> f32 {
    let r = length(q);
    let wobble = value_noise(q * 5.0 + vec2<f32>(3.1, 7.7));
    let edge = 0.86 + 0.07 * (wobble - 0.5);
    let ring = smoothstep(edge - 0.16, edge - 0.02, r) * (1.0 - smoothstep(edge, edge + 0.05, r));
    let n = 0.6 * value_noise(q * 3.2 + vec2<f32>(11.0, 5.0)) + 0.4 * value_noise(q * 7.5 + vec2<f32>(2.0, 19.0));
    let film = smoothstep(0.42, 0.58, n) * (1.0 - smoothstep(edge - 0.1, edge, r));
    return clamp(max(ring * (0.7 + 0.3 * wobble), 0.85 * film), 0.0, 1.0);
}

fn tonemap(c: vec3<f32>) -> vec3<f32> {
    // Identity up to the knee, then a smooth roll-off towards 1 so highlights do not clip hard.
    let knee = 0.8;
    let over = max(c - knee, vec3<f32>(0.0));
    let rolled = knee + (1.0 - knee) * (1.0 - exp(-over / (1.0 - knee)));
    return select(c, rolled, c > vec3<f32>(knee));
}

fn encode(c: vec3<f32>) -> vec3<f32> {
    let x = clamp(c, vec3<f32>(0.0), vec3<f32>(1.0));
    if (g.eye.w < 0.5) {
        return x;
    }
    let lo = 12.92 * x;
    let hi = 1.055 * pow(x, vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(hi, lo, x <= vec3<f32>(0.0031308));
}

@fragment
fn fs_main(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    // Derivatives first, in uniform control flow.
    let tile = max(in.params.z, 1e-4);
    let uv = in.world.xy / tile;
    let filter_w = fwidth(uv) + vec2<f32>(1e-4);

    var n = normalize(in.normal);
    if (!front) {
        n = -n;
    }
    let v = normalize(g.eye.xyz - in.world);
    let l = g.sun_dir.xyz;

    var albedo = in.color.rgb;
    if (in.params.z > 0.0) {
        albedo = albedo * mix(1.0, 0.8, checker(uv, filter_w));
    }

    let ndl = max(dot(n, l), 0.0);
    let hemi = mix(g.ground_ambient.rgb, g.sky_ambient.rgb, 0.5 * n.z + 0.5);
    let is_cup = in.params.w > 0.0;
    let ao = pow(in.occlusion, select(1.0, in.params.w, is_cup));
    let near = contact(in.world, n);
    var sun_vis = near * sun_shadow(in.world, n);
    if (is_cup) {
        sun_vis = sun_vis * cup_sun(in.local, in.local_sun);
    }
    let gloss = in.params.y;
    let shininess = mix(8.0, 110.0, gloss);
    let hv = normalize(l + v);
    let spec = select(0.0, pow(max(dot(n, hv), 0.0), shininess) * (0.04 + 0.5 * gloss), ndl > 0.0);

    var color = albedo * (g.sun_color.rgb * ndl * sun_vis + hemi * ao * near) + g.sun_color.rgb * spec * sun_vis;

    if (in.params.x > 0.5) {
        let rim = pow(1.0 - max(dot(n, v), 0.0), 2.0);
        color = color * 1.1 + g.highlight.rgb * (0.08 + 0.7 * rim);
    }
    var alpha = in.color.a;
    if (in.pattern > 0.5) {
        let cover = stain_coverage(in.local.xy);
        // Denser stain is darker as well as more opaque.
        color = color * mix(1.0, 0.6, cover);
        alpha = alpha * cover;
    }
    return vec4<f32>(encode(tonemap(color)), alpha);
}

// Below this coverage a translucent or stain pixel does not take the id of what is drawn there.
const ID_MIN_COVERAGE: f32 = 0.3;

struct IdOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) id: u32,
    // x: alpha, y: pattern.
    @location(1) @interpolate(flat) look: vec2<f32>,
    @location(2) local: vec3<f32>,
};

// The id pass: the same geometry through the same camera, writing each primitive's 24-bit object id.
@vertex
fn vs_id(v: VertexIn) -> IdOut {
    let model = mat4x4<f32>(v.m0, v.m1, v.m2, v.m3);
    var out: IdOut;
    out.clip = g.view_proj * (model * vec4<f32>(v.position, 1.0));
    // round(), not + 0.5: ids reach 2^23, where f32 has no room for halves.
    out.id = u32(round(max(v.extra.x, 0.0)));
    out.look = vec2<f32>(v.color.a, v.extra.y);
    out.local = v.position;
    return out;
}

@fragment
fn fs_id(in: IdOut) -> @location(0) vec4<f32> {
    var cover = in.look.x;
    if (in.look.y > 0.5) {
        cover = cover * stain_coverage(in.local.xy);
    }
    if (cover < ID_MIN_COVERAGE) {
        discard;
    }
    let id = in.id;
    return vec4<f32>(f32(id & 255u), f32((id >> 8u) & 255u), f32((id >> 16u) & 255u), 255.0) / 255.0;
}

// Highlight outline: the highlighted object's back faces pushed a few pixels outwards from its centre
// on screen, drawn in the flat highlight colour, so only a rim around its silhouette shows.
@vertex
fn vs_outline(v: VertexIn) -> @builtin(position) vec4<f32> {
    let model = mat4x4<f32>(v.m0, v.m1, v.m2, v.m3);
    var clip = g.view_proj * (model * vec4<f32>(v.position, 1.0));
    let centre = g.view_proj * model[3];
    if (clip.w > 1e-4 && centre.w > 1e-4) {
        let d = clip.xy / clip.w - centre.xy / centre.w;
        let len = length(d / g.counts.zw);
        if (len > 1e-4) {
            clip = vec4<f32>(clip.xy + d / len * clip.w, clip.zw);
        }
    }
    return clip;
}

@fragment
fn fs_outline() -> @location(0) vec4<f32> {
    return vec4<f32>(encode(g.highlight.rgb), 1.0);
}

struct SkyOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) ndc: vec2<f32>,
};

// One triangle covering the screen at the far plane; only pixels nothing else covered pass the depth test.
@vertex
fn vs_sky(@builtin(vertex_index) i: u32) -> SkyOut {
    let xy = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u)) * 2.0 - 1.0;
    var out: SkyOut;
    out.clip = vec4<f32>(xy, 1.0, 1.0);
    out.ndc = xy;
    return out;
}

@fragment
fn fs_sky(in: SkyOut) -> @location(0) vec4<f32> {
    let far = g.inv_view_proj * vec4<f32>(in.ndc, 1.0, 1.0);
    let near = g.inv_view_proj * vec4<f32>(in.ndc, 0.0, 1.0);
    let dir = normalize(far.xyz / far.w - near.xyz / near.w);
    var c: vec3<f32>;
    if (dir.z >= 0.0) {
        c = mix(g.horizon.rgb, g.zenith.rgb, pow(dir.z, 0.7));
    } else {
        c = mix(g.horizon.rgb, g.nadir.rgb, pow(min(-dir.z * 4.0, 1.0), 0.5));
    }
    return vec4<f32>(encode(c), 1.0);
}
