// Scene shader of the slider-twin renderer: coloured triangles in pixel coordinates.
//
// Vertices arrive in pixels (x right, y down, origin at the top-left corner of the
// target) with an sRGB colour and straight alpha. The vertex stage maps pixels to clip
// space; when the target format is an sRGB one, colours are decoded to linear first so
// the stored bytes come out as the colours asked for.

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

struct VertexIn {
    @location(0) pos_px: vec2<f32>,
    @location(1) colour: vec4<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) colour: vec4<f32>,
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
    var rgb = v.colour.rgb;
    if globals.srgb_target != 0u {
        rgb = srgb_to_linear(rgb);
    }
    out.colour = vec4<f32>(rgb, v.colour.a);
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    return in.colour;
}
