// Text shader of the slider-twin renderer: glyph quads textured from a glyph atlas.
//
// Vertices arrive in pixels (x right, y down, origin top-left) with atlas coordinates
// and an sRGB colour with straight alpha. The atlas (R8, nearest filtering) holds each
// glyph pixel's coverage (antialiased, 0 to 1); the fragment's alpha is the colour's alpha times that coverage.

struct Globals {
    // Target size in pixels.
    viewport_px: vec2<f32>,
    // 1 when the target format is sRGB-encoded (colours must be linear), else 0.
    srgb_target: u32,
    _pad: u32,
    // The frame pixel at the target's top-left corner: (0, 0) unless the target holds
    // only a part of the frame.
    origin_px: vec2<f32>,
    _pad2: vec2<f32>,
};

@group(0) @binding(0) var<uniform> globals: Globals;
@group(1) @binding(0) var atlas: texture_2d<f32>;
@group(1) @binding(1) var atlas_sampler: sampler;

struct VertexIn {
    @location(0) pos_px: vec2<f32>,
    @location(1) uv: vec2<f32>,
    @location(2) colour: vec4<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
    @location(1) colour: vec4<f32>,
};

fn srgb_to_linear(c: vec3<f32>) -> vec3<f32> {
    let lo = c / 12.92;
    let hi = pow((c + vec3<f32>(0.055)) / 1.055, vec3<f32>(2.4));
    return select(hi, lo, c <= vec3<f32>(0.04045));
}

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    let p = v.pos_px - globals.origin_px;
    let ndc = vec2<f32>(
        p.x / globals.viewport_px.x * 2.0 - 1.0,
        1.0 - p.y / globals.viewport_px.y * 2.0,
    );
    out.clip = vec4<f32>(ndc, 0.0, 1.0);
    out.uv = v.uv;
    var rgb = v.colour.rgb;
    if globals.srgb_target != 0u {
        rgb = srgb_to_linear(rgb);
    }
    out.colour = vec4<f32>(rgb, v.colour.a);
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    let coverage = textureSample(atlas, atlas_sampler, in.uv).r;
    return vec4<f32>(in.colour.rgb, in.colour.a * coverage);
}
