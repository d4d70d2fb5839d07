//! The renderer, in one test binary (one link of wgpu and the whole stack instead of
//! five): layer caching, golden frames with their pixel facts, pixels of frames drawn
//! from hand-made logs, the shaders, and the video writers.

mod render_common;
mod system_tools;

mod render {
    mod render_cache;
    mod render_contacts;
    mod render_golden;
    mod render_pixels;
    mod render_scopes;
    mod render_shaders;
    mod render_video;
}
