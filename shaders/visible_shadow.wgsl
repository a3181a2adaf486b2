// The visible-shadow scorer on the GPU: one workgroup scores one light direction.
//
// It follows the CPU reference (src/shadow/cpu.rs) step by step, in f32:
//   1. the object's shadow on the marker plane, in homogeneous plane coordinates scaled by v.z
//      (finite for grazing light): the convex hull of the projected vertices for convex
//      objects, the light-facing triangles for other closed meshes;
//   2. each polygon mapped to homogeneous pixels by H = K [r1 r2 t] and clipped to the image's
//      viewing cone before any division;
//   3. rows walked in parallel by the workgroup's threads: pixel centers inside follow the same
//      top-left rule as the CPU; a convex row is counted with two prefix-sum lookups, a union
//      row with popcounts of a row bitmap against bitsets of M and of the visible area.
// Counts differ from the CPU's only for pixel centers within a hair of a shadow edge.

struct Params {
    // Homography columns (plane x, y, w → homogeneous pixel).
    h0: vec4<f32>,
    h1: vec4<f32>,
    h2: vec4<f32>,
    width: u32,
    height: u32,
    // 0: convex hull of `points`; 1: union of triangles (3 points each).
    mode: u32,
    // Vertices (mode 0) or triangles (mode 1).
    count: u32,
    // 1 when triangles facing away from the light may be skipped (closed meshes).
    cull: u32,
    // u32 words per row of the bitsets.
    words_per_row: u32,
    // Directions in this dispatch.
    directions: u32,
    _pad: u32,
};

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> points: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> normals: array<vec4<f32>>;
// Per row, width + 1 running counts (first entry 0).
@group(0) @binding(3) var<storage, read> prefix_hit: array<u32>;
@group(0) @binding(4) var<storage, read> prefix_visible: array<u32>;
@group(0) @binding(5) var<storage, read> hit_bits: array<u32>;
@group(0) @binding(6) var<storage, read> visible_bits: array<u32>;
@group(0) @binding(7) var<storage, read> lights: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read_write> counts: array<vec2<u32>>;

const THREADS: u32 = 64u;
// Limits of the shared tables; the host checks them and keeps such meshes on the CPU.
// Workgroup memory is 16 KiB in WebGPU's default limits, so one table of 2D points serves both
// modes: union mode keeps each clipped triangle in 8 slots; convex mode keeps the projected
// vertices from GROUND_BASE on and writes the clipped hull at the start.
const MAX_POINTS: u32 = 640u;
const GROUND_BASE: u32 = 640u;
const MAX_HULL: u32 = 100u;
const MAX_TRIANGLES: u32 = 160u;
// A triangle clipped by four planes has at most 7 vertices.
const TRI_SLOTS: u32 = 8u;
const MAX_POLY_VERTS: u32 = 1280u; // MAX_TRIANGLES * TRI_SLOTS = GROUND_BASE + MAX_POINTS
const MAX_ROW_WORDS: u32 = 64u;    // 2048 pixels per row in union mode

var<workgroup> poly: array<vec2<f32>, MAX_POLY_VERTS>;
// Per polygon: first vertex in `poly` and vertex count (0 = empty).
var<workgroup> poly_first: array<u32, MAX_TRIANGLES>;
var<workgroup> poly_len: array<u32, MAX_TRIANGLES>;
var<workgroup> polygons: u32;
var<workgroup> row_lo: atomic<i32>;
var<workgroup> row_hi: atomic<i32>;
var<workgroup> total_hit: atomic<u32>;
var<workgroup> total_visible: atomic<u32>;

fn homography(g: vec3<f32>) -> vec3<f32> {
    return params.h0.xyz * g.x + params.h1.xyz * g.y + params.h2.xyz * g.z;
}

fn scaled_shadow_point(p: vec3<f32>, v: vec3<f32>) -> vec2<f32> {
    return vec2<f32>(v.z * p.x - p.z * v.x, v.z * p.y - p.z * v.y);
}

// Clips a convex polygon (homogeneous pixels) to the image's viewing cone and writes its
// pixel coordinates to poly[first..]; returns the vertex count (0 when nothing is left).
// `src` holds up to 8 input vertices (triangles), or the hull is clipped vertex by vertex
// through `clip_hull` below.
fn clip_small(src_in: array<vec3<f32>, 12>, n_in: u32, first: u32) -> u32 {
    var src = src_in;
    var n = n_in;
    var dst: array<vec3<f32>, 12>;
    for (var plane = 0u; plane < 4u; plane++) {
        let f = cone_plane(plane);
        var m = 0u;
        for (var k = 0u; k < n; k++) {
            let a = src[k];
            let b = src[(k + 1u) % n];
            let da = dot(f, a);
            let db = dot(f, b);
            if (da >= 0.0 && m < 12u) {
                dst[m] = a;
                m++;
            }
            if ((da >= 0.0) != (db >= 0.0) && m < 12u) {
                dst[m] = a + (b - a) * (da / (da - db));
                m++;
            }
        }
        src = dst;
        n = m;
        if (n < 3u) {
            return 0u;
        }
    }
    for (var k = 0u; k < n; k++) {
        if (src[k].z <= 0.0) {
            return 0u;
        }
        poly[first + k] = src[k].xy / src[k].z;
    }
    return n;
}

var<workgroup> hull_h: array<vec3<f32>, 2u * (MAX_HULL + 4u)>;

// Clips hull_h[0..n] (homogeneous pixels) to the viewing cone, writing pixel coordinates to
// poly[0..]; returns the vertex count.
fn clip_hull_h(n_in: u32) -> u32 {
    var n = n_in;
    var src_base = 0u;
    var dst_base = MAX_HULL + 4u;
    for (var plane = 0u; plane < 4u; plane++) {
        let f = cone_plane(plane);
        var m = 0u;
        for (var k = 0u; k < n; k++) {
            let a = hull_h[src_base + k];
            let b = hull_h[src_base + (k + 1u) % n];
            let da = dot(f, a);
            let db = dot(f, b);
            if (da >= 0.0 && m < MAX_HULL + 4u) {
                hull_h[dst_base + m] = a;
                m++;
            }
            if ((da >= 0.0) != (db >= 0.0) && m < MAX_HULL + 4u) {
                hull_h[dst_base + m] = a + (b - a) * (da / (da - db));
                m++;
            }
        }
        let t = src_base;
        src_base = dst_base;
        dst_base = t;
        n = m;
        if (n < 3u) {
            return 0u;
        }
    }
    for (var k = 0u; k < n; k++) {
        let p = hull_h[src_base + k];
        if (p.z <= 0.0) {
            return 0u;
        }
        poly[k] = p.xy / p.z;
    }
    return n;
}

// The viewing cone's four sides as linear functions of a homogeneous pixel h, each ≥ 0
// inside: x ≥ 0, x ≤ width·z, y ≥ 0, y ≤ height·z (together they imply z ≥ 0).
fn cone_plane(i: u32) -> vec3<f32> {
    switch i {
        case 0u: { return vec3<f32>(1.0, 0.0, 0.0); }
        case 1u: { return vec3<f32>(-1.0, 0.0, f32(params.width)); }
        case 2u: { return vec3<f32>(0.0, 1.0, 0.0); }
        default: { return vec3<f32>(0.0, -1.0, f32(params.height)); }
    }
}

fn cross2(o: vec2<f32>, a: vec2<f32>, b: vec2<f32>) -> f32 {
    return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
}

fn ground(k: u32) -> vec2<f32> {
    return poly[GROUND_BASE + k];
}

// Gift wrapping over the projected vertices: writes the hull, homogeneous pixels, to hull_h; returns its
// vertex count. Collinear points are skipped (the farthest one is kept).
fn hull_to_pixels(n: u32, vz: f32) -> u32 {
    if (n < 3u) {
        return 0u;
    }
    var start = 0u;
    for (var k = 1u; k < n; k++) {
        let p = ground(k);
        let s = ground(start);
        if (p.x < s.x || (p.x == s.x && p.y < s.y)) {
            start = k;
        }
    }
    var count = 0u;
    var current = start;
    loop {
        hull_h[count] = homography(vec3<f32>(ground(current), vz));
        count++;
        var next = (current + 1u) % n;
        let o = ground(current);
        for (var k = 0u; k < n; k++) {
            if (k == current) {
                continue;
            }
            let c = cross2(o, ground(next), ground(k));
            let farther = dot(ground(k) - o, ground(k) - o) > dot(ground(next) - o, ground(next) - o);
            // k is clockwise of next (or collinear and farther): wrap to it.
            if (c < 0.0 || (c == 0.0 && farther)) {
                next = k;
            }
        }
        current = next;
        if (current == start || count >= MAX_HULL) {
            break;
        }
    }
    return count;
}

// Left and right crossings of row center yc with polygon `p` (pixel coordinates).
fn row_span(first: u32, len: u32, yc: f32) -> vec2<f32> {
    var xl = 1e30;
    var xr = -1e30;
    for (var k = 0u; k < len; k++) {
        let a = poly[first + k];
        let b = poly[first + (k + 1u) % len];
        if (a.y == b.y) {
            continue;
        }
        var top = a;
        var bottom = b;
        if (b.y < a.y) {
            top = b;
            bottom = a;
        }
        if (top.y <= yc && yc < bottom.y) {
            let x = top.x + (yc - top.y) * ((bottom.x - top.x) / (bottom.y - top.y));
            xl = min(xl, x);
            xr = max(xr, x);
        }
    }
    return vec2<f32>(xl, xr);
}

// Pixel columns [x0, x1) whose centers lie in [xl, xr), clamped to the image.
fn span_columns(s: vec2<f32>) -> vec2<u32> {
    if (s.x > s.y) {
        return vec2<u32>(0u, 0u);
    }
    let w = f32(params.width);
    let x0 = clamp(ceil(s.x - 0.5), 0.0, w);
    let x1 = clamp(ceil(s.y - 0.5), 0.0, w);
    return vec2<u32>(u32(x0), u32(x1));
}

fn set_bits(words: ptr<function, array<u32, MAX_ROW_WORDS>>, x0: u32, x1: u32) {
    for (var x = x0; x < x1;) {
        let word = x / 32u;
        let bit = x % 32u;
        let n = min(32u - bit, x1 - x);
        var m = 0xffffffffu;
        if (n < 32u) {
            m = ((1u << n) - 1u) << bit;
        }
        (*words)[word] = (*words)[word] | m;
        x += n;
    }
}

@compute @workgroup_size(64)
fn main(@builtin(workgroup_id) group: vec3<u32>, @builtin(local_invocation_index) tid: u32) {
    let index = group.x + group.y * 65535u;
    if (index >= params.directions) {
        return; // uniform across the workgroup
    }
    let raw = lights[index].xyz;
    let valid = raw.z > 1e-12 && length(raw) > 0.0;
    let v = normalize(select(vec3<f32>(0.0, 0.0, 1.0), raw, valid));

    if (tid == 0u) {
        atomicStore(&row_lo, 1 << 30);
        atomicStore(&row_hi, -(1 << 30));
        atomicStore(&total_hit, 0u);
        atomicStore(&total_visible, 0u);
        polygons = 0u;
    }
    workgroupBarrier();

    if (params.mode == 0u) {
        // Convex: all threads project the vertices, thread 0 wraps and clips the hull.
        for (var k = tid; k < params.count; k += THREADS) {
            poly[GROUND_BASE + k] = scaled_shadow_point(points[k].xyz, v);
        }
        workgroupBarrier();
        if (tid == 0u && valid) {
            let n = hull_to_pixels(params.count, v.z);
            let m = clip_hull_h(n);
            poly_first[0] = 0u;
            poly_len[0] = m;
            polygons = 1u;
        }
    } else {
        // Union: each thread projects and clips some triangles.
        for (var t = tid; t < params.count; t += THREADS) {
            var len = 0u;
            let facing = params.cull == 0u || dot(normals[t].xyz, v) > 0.0;
            if (valid && facing) {
                var tri: array<vec3<f32>, 12>;
                for (var k = 0u; k < 3u; k++) {
                    let g = scaled_shadow_point(points[3u * t + k].xyz, v);
                    tri[k] = homography(vec3<f32>(g, v.z));
                }
                len = clip_small(tri, 3u, t * TRI_SLOTS);
            }
            poly_first[t] = t * TRI_SLOTS;
            poly_len[t] = len;
        }
        if (tid == 0u) {
            polygons = params.count;
        }
    }
    workgroupBarrier();

    // The rows any polygon reaches.
    let npoly = polygons;
    for (var p = tid; p < npoly; p += THREADS) {
        let len = poly_len[p];
        if (len == 0u) {
            continue;
        }
        var ymin = 1e30;
        var ymax = -1e30;
        for (var k = 0u; k < len; k++) {
            ymin = min(ymin, poly[poly_first[p] + k].y);
            ymax = max(ymax, poly[poly_first[p] + k].y);
        }
        let lo = i32(max(ceil(ymin - 0.5), 0.0));
        let hi = i32(min(ceil(ymax - 0.5), f32(params.height)));
        atomicMin(&row_lo, lo);
        atomicMax(&row_hi, hi);
    }
    workgroupBarrier();

    let lo = atomicLoad(&row_lo);
    let hi = atomicLoad(&row_hi);
    let stride = params.width + 1u;
    var hit = 0u;
    var visible = 0u;
    for (var row = lo + i32(tid); row < hi; row += i32(THREADS)) {
        let r = u32(row);
        let yc = f32(row) + 0.5;
        if (params.mode == 0u) {
            let c = span_columns(row_span(poly_first[0], poly_len[0], yc));
            if (c.y > c.x) {
                hit += prefix_hit[r * stride + c.y] - prefix_hit[r * stride + c.x];
                visible += prefix_visible[r * stride + c.y] - prefix_visible[r * stride + c.x];
            }
        } else {
            var words: array<u32, MAX_ROW_WORDS>;
            var wlo = MAX_ROW_WORDS;
            var whi = 0u;
            for (var p = 0u; p < npoly; p++) {
                let len = poly_len[p];
                if (len == 0u) {
                    continue;
                }
                let c = span_columns(row_span(poly_first[p], len, yc));
                if (c.y > c.x) {
                    set_bits(&words, c.x, c.y);
                    wlo = min(wlo, c.x / 32u);
                    whi = max(whi, (c.y - 1u) / 32u + 1u);
                }
            }
            let base = r * params.words_per_row;
            for (var k = wlo; k < whi; k++) {
                hit += countOneBits(words[k] & hit_bits[base + k]);
                visible += countOneBits(words[k] & visible_bits[base + k]);
            }
        }
    }
    atomicAdd(&total_hit, hit);
    atomicAdd(&total_visible, visible);
    workgroupBarrier();
    if (tid == 0u) {
        counts[index] = vec2<u32>(atomicLoad(&total_hit), atomicLoad(&total_visible));
    }
}
