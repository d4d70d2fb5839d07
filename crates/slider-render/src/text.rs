//! The scene's text (HUD, legend, scale bar) in DejaVu Sans ([`super::fonts`], the
//! typeface of the scope panels too), antialiased, from a glyph atlas.
//!
//! What it does: the glyphs of ASCII, Latin-1 and Greek are rasterised once with
//! `ab_glyph` (coverage 0-255) into an R8 texture atlas ([`GlyphAtlas`]) at each text
//! scale 1 to [`ATLAS_SCALES`], packed in shelves; [`draw_text`] lays one textured quad
//! per glyph on whole pixels along the pen (advances and kerning from the font), sampled
//! with nearest filtering so each texel is one pixel (`shaders/text.wgsl` blends the
//! colour by the coverage). Inputs: the text, its top-left corner, the text scale, the
//! colour. Output: quads in [`Mesh::text`].
//!
//! Sizes: a text scale `s` sets the em to `EM_PX_PER_SCALE * s` pixels and a line box of
//! `GLYPH_PX * s` pixels (capitals fill it; descenders go below it, into the line gap the
//! layouts leave). Limits: scales above [`ATLAS_SCALES`] magnify the largest glyphs
//! (blockier); characters DejaVu Sans lacks, and any outside the rasterised blocks, are
//! drawn as `?`.

use super::frame::Rgba8;
use super::mesh::{Mesh, TextVertex};
use ab_glyph::{Font, FontRef, PxScale, ScaleFont, point};
use std::sync::OnceLock;

/// Height of the line box at text scale 1 (px).
pub const GLYPH_PX: u32 = 8;

/// The em at text scale 1 (px): DejaVu Sans's capitals are 0.73 em, so they fill the box.
pub const EM_PX_PER_SCALE: f32 = 10.0;

/// The baseline below the top of the line box at text scale 1 (px): ascenders (0.76 em)
/// start at its top.
const BASELINE_PX_PER_SCALE: f32 = 7.8;

/// Text scales rasterised at their own size.
pub const ATLAS_SCALES: u32 = 4;

/// Side of the atlas texture in texels (square).
pub const ATLAS_PX: u32 = 1024;

/// One glyph at one scale: where its bitmap lies in the atlas and relative to the pen.
#[derive(Debug, Clone, Copy, PartialEq)]
struct GlyphBox {
    /// Atlas texels `[x, y, w, h]` (empty for a blank glyph).
    texels: [u32; 4],
    /// Bitmap top-left relative to the pen on the baseline (px).
    offset_px: [f32; 2],
    advance_px: f32,
}

/// Every glyph the renderer draws, rasterised once (see the module doc).
pub struct GlyphAtlas {
    /// `ATLAS_PX * ATLAS_PX` coverage texels, row by row, top row first.
    pub texels: Vec<u8>,
    /// Per scale 1..=ATLAS_SCALES: `(char, glyph)`, sorted by char.
    glyphs: Vec<Vec<(char, GlyphBox)>>,
    font: FontRef<'static>,
}

fn font() -> FontRef<'static> {
    FontRef::try_from_slice(super::fonts::DEJAVU_SANS_TTF).expect("the shipped DejaVu Sans parses")
}

/// ab_glyph's scale for an em of `em_px` (its `PxScale` is the ascent-to-descent height).
fn px_scale(font: &FontRef<'static>, em_px: f32) -> PxScale {
    let units = font.units_per_em().expect("DejaVu Sans has units per em");
    PxScale::from(em_px * font.height_unscaled() / units)
}

impl GlyphAtlas {
    fn build() -> Self {
        let font = font();
        let chars: Vec<char> = (' '..='~')
            .chain('\u{a0}'..='\u{ff}')
            .chain('\u{391}'..='\u{3c9}')
            .filter(|c| *c == ' ' || *c == '?' || font.glyph_id(*c).0 != 0)
            .collect();
        let mut texels = vec![0u8; (ATLAS_PX * ATLAS_PX) as usize];
        let (mut x, mut y, mut row_h) = (1u32, 1u32, 0u32);
        let mut glyphs = Vec::new();
        for scale in 1..=ATLAS_SCALES {
            let px = px_scale(&font, EM_PX_PER_SCALE * scale as f32);
            let scaled = font.as_scaled(px);
            let mut list = Vec::with_capacity(chars.len());
            for &c in &chars {
                let id = font.glyph_id(c);
                let advance_px = scaled.h_advance(id);
                let glyph = id.with_scale_and_position(px, point(0.0, 0.0));
                let Some(outline) = font.outline_glyph(glyph) else {
                    list.push((
                        c,
                        GlyphBox {
                            texels: [0; 4],
                            offset_px: [0.0; 2],
                            advance_px,
                        },
                    ));
                    continue;
                };
                let b = outline.px_bounds();
                let (w, h) = (b.width().ceil() as u32, b.height().ceil() as u32);
                if x + w + 1 > ATLAS_PX {
                    x = 1;
                    y += row_h + 1;
                    row_h = 0;
                }
                assert!(y + h < ATLAS_PX, "the glyph atlas is too small");
                let (ox, oy) = (x, y);
                outline.draw(|gx, gy, cov| {
                    if gx < w && gy < h {
                        let i = ((oy + gy) * ATLAS_PX + ox + gx) as usize;
                        texels[i] = (cov.clamp(0.0, 1.0) * 255.0).round() as u8;
                    }
                });
                list.push((
                    c,
                    GlyphBox {
                        texels: [ox, oy, w, h],
                        offset_px: [b.min.x, b.min.y],
                        advance_px,
                    },
                ));
                x += w + 1;
                row_h = row_h.max(h);
            }
            list.sort_by_key(|g| g.0);
            glyphs.push(list);
        }
        Self {
            texels,
            glyphs,
            font,
        }
    }

    /// The atlas (built on first use).
    pub fn get() -> &'static GlyphAtlas {
        static ATLAS: OnceLock<GlyphAtlas> = OnceLock::new();
        ATLAS.get_or_init(GlyphAtlas::build)
    }

    /// The glyph of `c` at atlas scale `s` (1..=ATLAS_SCALES), `?`'s when it has none.
    fn glyph(&self, s: u32, c: char) -> GlyphBox {
        let list = &self.glyphs[(s - 1) as usize];
        let find = |c: char| {
            list.binary_search_by_key(&c, |g| g.0)
                .ok()
                .map(|i| list[i].1)
        };
        find(c).or_else(|| find('?')).expect("the atlas has `?`")
    }

    /// Kerning between `a` and `b` at atlas scale `s` (px).
    fn kern(&self, s: u32, a: char, b: char) -> f32 {
        let scaled = self
            .font
            .as_scaled(px_scale(&self.font, EM_PX_PER_SCALE * s as f32));
        scaled.kern(self.font.glyph_id(a), self.font.glyph_id(b))
    }
}

/// The atlas scale for text scale `scale` and the magnification over it.
fn atlas_scale(scale: u32) -> (u32, f32) {
    let s = scale.clamp(1, ATLAS_SCALES);
    (s, scale.max(1) as f32 / s as f32)
}

/// Pen positions of `text`'s glyphs from 0 along the baseline, and the pen at the end (px).
fn layout(atlas: &GlyphAtlas, text: &str, scale: u32) -> (Vec<(char, f32)>, f32) {
    let (s, mag) = atlas_scale(scale);
    let mut pen = 0.0;
    let mut prev: Option<char> = None;
    let mut out = Vec::with_capacity(text.len());
    for c in text.chars() {
        if let Some(p) = prev {
            pen += atlas.kern(s, p, c) * mag;
        }
        out.push((c, pen));
        pen += atlas.glyph(s, c).advance_px * mag;
        prev = Some(c);
    }
    (out, pen)
}

/// Size in pixels of `text` drawn at `scale` on one line: `[width, height]` (the line box).
pub fn text_size_px(text: &str, scale: u32) -> [u32; 2] {
    let (_, end) = layout(GlyphAtlas::get(), text, scale);
    [end.ceil().max(0.0) as u32, GLYPH_PX * scale]
}

/// Draws `text` with the top-left corner of its line box at `origin_px` (rounded to whole
/// pixels): one textured quad per glyph into [`Mesh::text`].
pub fn draw_text(mesh: &mut Mesh, origin_px: [f32; 2], text: &str, scale: u32, colour: Rgba8) {
    let atlas = GlyphAtlas::get();
    let (s, mag) = atlas_scale(scale);
    let x0 = origin_px[0].round();
    let baseline = (origin_px[1] + BASELINE_PX_PER_SCALE * scale as f32).round();
    let k = 1.0 / ATLAS_PX as f32;
    let (pens, _) = layout(atlas, text, scale);
    for (c, pen) in pens {
        let g = atlas.glyph(s, c);
        let [tx, ty, tw, th] = g.texels;
        if tw == 0 || th == 0 {
            continue;
        }
        let gx = (x0 + pen + g.offset_px[0] * mag).round();
        let gy = (baseline + g.offset_px[1] * mag).round();
        let (w, h) = (tw as f32 * mag, th as f32 * mag);
        let [u0, v0, u1, v1] = [
            tx as f32 * k,
            ty as f32 * k,
            (tx + tw) as f32 * k,
            (ty + th) as f32 * k,
        ];
        let v = |x: f32, y: f32, u: f32, w: f32| TextVertex {
            pos_px: [x, y],
            uv: [u, w],
            colour,
        };
        let (a, b) = (v(gx, gy, u0, v0), v(gx + w, gy, u1, v0));
        let (c2, d) = (v(gx + w, gy + h, u1, v1), v(gx, gy + h, u0, v1));
        mesh.text.extend_from_slice(&[a, b, c2, a, c2, d]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn greek_and_unknown_characters_have_glyphs() {
        let atlas = GlyphAtlas::get();
        for s in 1..=ATLAS_SCALES {
            assert_ne!(atlas.glyph(s, 'θ'), atlas.glyph(s, '?'));
            assert_ne!(atlas.glyph(s, 'ρ'), atlas.glyph(s, '?'));
            assert_eq!(atlas.glyph(s, '\u{2603}'), atlas.glyph(s, '?'));
        }
    }

    #[test]
    fn glyph_bitmaps_are_antialiased_and_sized_by_the_em() {
        let atlas = GlyphAtlas::get();
        for s in 1..=ATLAS_SCALES {
            // DejaVu Sans's capital H is 0.729 em tall: 7.29 px per scale, so its bitmap
            // is 8 s px within a pixel, and its advance 0.752 em
            let h = atlas.glyph(s, 'H');
            let em = EM_PX_PER_SCALE * s as f32;
            assert!(
                (h.texels[3] as f32 - 0.729 * em).abs() <= 1.0,
                "H at scale {s}: {:?}",
                h.texels
            );
            assert!((h.advance_px - 0.752 * em).abs() < 0.05, "{}", h.advance_px);
            let [x, y, w, hh] = atlas.glyph(s, 'o').texels;
            let cov: Vec<u8> = (y..y + hh)
                .flat_map(|r| (x..x + w).map(move |c| (r, c)))
                .map(|(r, c)| atlas.texels[(r * ATLAS_PX + c) as usize])
                .collect();
            // a round glyph has edge pixels partly covered: antialiased, not a bitmap font
            assert!(cov.iter().any(|&c| c > 20 && c < 235), "scale {s}");
            assert!(cov.contains(&255) || s == 1, "scale {s}");
        }
    }

    #[test]
    fn text_quads_lie_inside_the_text_box_and_advance_by_the_font() {
        let mut m = Mesh::default();
        draw_text(&mut m, [10.0, 20.0], "A b", 2, [0, 0, 0, 255]);
        let [w, h] = text_size_px("A b", 2);
        assert_eq!(m.text.len(), 12, "two glyph quads, none for the space");
        for v in &m.text {
            assert!(v.pos_px[0] >= 10.0 && v.pos_px[0] <= 10.0 + w as f32 + 1.0);
            // the capital and the ascender of b lie in the line box
            assert!(v.pos_px[1] >= 20.0 && v.pos_px[1] <= 20.0 + h as f32 + 1.0);
        }
        // proportional: "il" is narrower than "mw"
        assert!(text_size_px("il", 2)[0] < text_size_px("mw", 2)[0]);
        // scales above the atlas's magnify: twice the width of scale 4 at 8, to a pixel
        let (w4, w8) = (text_size_px("slider", 4)[0], text_size_px("slider", 8)[0]);
        assert!((w8 as f32 - 2.0 * w4 as f32).abs() <= 2.0, "{w4} {w8}");
    }
}
