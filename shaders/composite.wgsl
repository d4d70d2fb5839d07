// Composite shader of the slider-twin renderer: lays a layer over the picture already in
// the target.
//
// The layer holds a part of the frame, drawn (multisampled, then resolved) over
// transparent black with alpha blending, so its texels are premultiplied colours; the
// pipeline blends them with (One, OneMinusSrcAlpha) over the target. Vertices are the
// corners of the part in clip space, with the layer texel each corner maps to; every
// other pixel of the target keeps what it had.

@group(0) @binding(0) var layer: texture_2d<f32>;

struct VertexIn {
    @location(0) pos_ndc: vec2<f32>,
    @location(1) layer_px: vec2<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) layer_px: vec2<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = vec4<f32>(v.pos_ndc, 0.0, 1.0);
    out.layer_px = v.layer_px;
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    return textureLoad(layer, vec2<i32>(floor(in.layer_px)), 0);
}
