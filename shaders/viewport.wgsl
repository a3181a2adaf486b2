// The app's viewport: the camera frame, the object's cast shadow darkening it, the mask layers
// and the virtual object, all drawn in the frame's pixel coordinates (docs/conventions.md: pixel (i, j)
// covers [i, i+1) × [j, j+1)). The CPU projects geometry with the scene's camera in f64 and
// hands homogeneous image coordinates (u·w, v·w, w), w = depth: the GPU's clipping then cuts
// away whatever lies behind the camera, as the library's scorer clips its shadow polygons.

struct View {
    // Image pixel → clip space of the viewport: x = u·a.x + a.y, y = v·a.z + a.w.
    to_viewport: vec4<f32>,
    // Image pixel → clip space of the frame-sized shadow texture.
    to_image: vec4<f32>,
    // x: how much the cast shadow darkens the frame; y: overlay opacity.
    style: vec4<f32>,
};

@group(0) @binding(0) var<uniform> view: View;
@group(1) @binding(0) var texel_sampler: sampler;
@group(1) @binding(1) var frame_tex: texture_2d<f32>;
@group(1) @binding(2) var shadow_tex: texture_2d<f32>;
@group(1) @binding(3) var overlay_tex: texture_2d<f32>;

fn clip(h: vec3<f32>, t: vec4<f32>) -> vec4<f32> {
    return vec4<f32>(h.x * t.x + h.z * t.y, h.y * t.z + h.z * t.w, 0.0, h.z);
}

// Geometry: the object's triangles (shaded on the CPU) and its shadow on the plane.
struct GeometryIn {
    @location(0) image_h: vec3<f32>,
    @location(1) color: vec4<f32>,
};
struct GeometryOut {
    @builtin(position) position: vec4<f32>,
    @location(0) color: vec4<f32>,
};

@vertex
fn object_vs(v: GeometryIn) -> GeometryOut {
    return GeometryOut(clip(v.image_h, view.to_viewport), v.color);
}

@vertex
fn shadow_vs(v: GeometryIn) -> GeometryOut {
    return GeometryOut(clip(v.image_h, view.to_image), v.color);
}

@fragment
fn geometry_fs(v: GeometryOut) -> @location(0) vec4<f32> {
    return v.color;
}

// Textured quads: the frame (with the cast shadow) and the overlay of mask layers.
struct QuadIn {
    @location(0) image: vec2<f32>,
    @location(1) uv: vec2<f32>,
};
struct QuadOut {
    @builtin(position) position: vec4<f32>,
    @location(0) uv: vec2<f32>,
};

@vertex
fn quad_vs(v: QuadIn) -> QuadOut {
    return QuadOut(clip(vec3<f32>(v.image, 1.0), view.to_viewport), v.uv);
}

@fragment
fn frame_fs(v: QuadOut) -> @location(0) vec4<f32> {
    let color = textureSample(frame_tex, texel_sampler, v.uv);
    let shadow = textureSample(shadow_tex, texel_sampler, v.uv).r;
    return vec4<f32>(color.rgb * (1.0 - view.style.x * shadow), 1.0);
}

@fragment
fn overlay_fs(v: QuadOut) -> @location(0) vec4<f32> {
    let c = textureSample(overlay_tex, texel_sampler, v.uv);
    return vec4<f32>(c.rgb, c.a * view.style.y);
}
