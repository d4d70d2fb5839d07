//! Text from the 8x8 bitmap font of the `font8x8` crate (public-domain glyphs by Daniel
//! Hepper, crate under MIT), compiled in from the crate: the renderer reads no font file.
//! (The DejaVu Sans in `assets/fonts/` is the report's figure font, not used here.)
//!
//! The glyphs are rasterised once into a small texture atlas ([`GlyphAtlas`]); each
//! character is one textured quad of `8 * scale` pixels, placed on whole pixels and
//! sampled with nearest filtering so glyphs stay crisp (`shaders/text.wgsl`). Covers
//! ASCII, Latin-1 and Greek (θ, ρ); anything else is drawn as `?`.

use super::frame::Rgba8;
use super::mesh::{Mesh, TextVertex};
use font8x8::{BASIC_FONTS, GREEK_FONTS, LATIN_FONTS, UnicodeFonts};
use std::sync::OnceLock;

/// Width and height of one glyph cell in font pixels.
pub const GLYPH_PX: u32 = 8;

fn glyph(c: char) -> [u8; 8] {
    // font8x8 draws '|' as a broken bar; a solid one reads better in "|e|".
    if c == '|' {
        return [0x18; 8];
    }
    BASIC_FONTS
        .get(c)
        .or_else(|| LATIN_FONTS.get(c))
        .or_else(|| GREEK_FONTS.get(c))
        .or_else(|| BASIC_FONTS.get('?'))
        .unwrap_or([0; 8])
}

/// Glyph cells per row and per column of the atlas.
const ATLAS_CELLS: u32 = 16;

/// Size of the atlas texture in texels (square).
pub const ATLAS_PX: u32 = ATLAS_CELLS * GLYPH_PX;

/// Every glyph the renderer can draw, rasterised once into an `ATLAS_PX` square R8
/// texture (255 lit, 0 dark) of 8x8 cells: ASCII, Latin-1 and Greek.
pub struct GlyphAtlas {
    /// `ATLAS_PX * ATLAS_PX` texels, row by row, top row first.
    pub texels: Vec<u8>,
    /// `(char, cell)`, sorted by char.
    cells: Vec<(char, u16)>,
    fallback: u16,
}

impl GlyphAtlas {
    fn build() -> Self {
        let mut chars: Vec<char> = (' '..='~').chain('\u{a0}'..='\u{ff}').collect();
        chars.extend(GREEK_FONTS.iter().map(|g| g.char()));
        chars.sort_unstable();
        chars.dedup();
        chars.truncate((ATLAS_CELLS * ATLAS_CELLS) as usize);
        let mut texels = vec![0u8; (ATLAS_PX * ATLAS_PX) as usize];
        let mut cells = Vec::with_capacity(chars.len());
        for (i, &c) in chars.iter().enumerate() {
            let (cx, cy) = (i as u32 % ATLAS_CELLS, i as u32 / ATLAS_CELLS);
            for (row, bits) in glyph(c).iter().enumerate() {
                for col in 0..GLYPH_PX {
                    if bits & (1 << col) != 0 {
                        let x = cx * GLYPH_PX + col;
                        let y = cy * GLYPH_PX + row as u32;
                        texels[(y * ATLAS_PX + x) as usize] = 255;
                    }
                }
            }
            cells.push((c, i as u16));
        }
        let fallback = cells
            .binary_search_by_key(&'?', |&(c, _)| c)
            .map(|i| cells[i].1)
            .unwrap_or(0);
        Self {
            texels,
            cells,
            fallback,
        }
    }

    /// The atlas (built on first use).
    pub fn get() -> &'static GlyphAtlas {
        static ATLAS: OnceLock<GlyphAtlas> = OnceLock::new();
        ATLAS.get_or_init(GlyphAtlas::build)
    }

    /// The cell of `c` (the cell of `?` for characters the font lacks).
    pub fn cell(&self, c: char) -> u16 {
        match self.cells.binary_search_by_key(&c, |&(k, _)| k) {
            Ok(i) => self.cells[i].1,
            Err(_) => self.fallback,
        }
    }

    /// Texture coordinates `[u0, v0, u1, v1]` of a cell.
    pub fn uv(&self, cell: u16) -> [f32; 4] {
        let (cx, cy) = (u32::from(cell) % ATLAS_CELLS, u32::from(cell) / ATLAS_CELLS);
        let k = 1.0 / ATLAS_CELLS as f32;
        [
            cx as f32 * k,
            cy as f32 * k,
            (cx + 1) as f32 * k,
            (cy + 1) as f32 * k,
        ]
    }
}

/// Size in pixels of `text` drawn at `scale` on one line: `[width, height]`.
pub fn text_size_px(text: &str, scale: u32) -> [u32; 2] {
    let n = text.chars().count() as u32;
    [n * GLYPH_PX * scale, GLYPH_PX * scale]
}

/// Draws `text` with its top-left corner at `origin_px` (rounded to whole pixels):
/// one textured quad per glyph into [`Mesh::text`].
pub fn draw_text(mesh: &mut Mesh, origin_px: [f32; 2], text: &str, scale: u32, colour: Rgba8) {
    let atlas = GlyphAtlas::get();
    let size = (GLYPH_PX * scale) as f32;
    let x0 = origin_px[0].round();
    let y0 = origin_px[1].round();
    for (k, c) in text.chars().enumerate() {
        if c == ' ' {
            continue;
        }
        let [u0, v0, u1, v1] = atlas.uv(atlas.cell(c));
        let gx = x0 + k as f32 * size;
        let v = |x: f32, y: f32, u: f32, w: f32| TextVertex {
            pos_px: [x, y],
            uv: [u, w],
            colour,
        };
        let (a, b) = (v(gx, y0, u0, v0), v(gx + size, y0, u1, v0));
        let (c2, d) = (v(gx + size, y0 + size, u1, v1), v(gx, y0 + size, u0, v1));
        mesh.text.extend_from_slice(&[a, b, c2, a, c2, d]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn greek_and_unknown_characters_have_glyphs() {
        assert_ne!(glyph('θ'), [0; 8]);
        assert_ne!(glyph('ρ'), [0; 8]);
        assert_eq!(glyph('\u{2603}'), glyph('?'));
        let atlas = GlyphAtlas::get();
        assert_ne!(atlas.cell('θ'), atlas.cell('?'));
        assert_eq!(atlas.cell('\u{2603}'), atlas.cell('?'));
    }

    #[test]
    fn atlas_cells_hold_their_glyphs() {
        let atlas = GlyphAtlas::get();
        for c in ('!'..='~').chain("θρäé".chars()) {
            let [u0, v0, _, _] = atlas.uv(atlas.cell(c));
            let (x0, y0) = ((u0 * ATLAS_PX as f32) as u32, (v0 * ATLAS_PX as f32) as u32);
            for (row, bits) in glyph(c).iter().enumerate() {
                for col in 0..GLYPH_PX {
                    let t = atlas.texels[((y0 + row as u32) * ATLAS_PX + x0 + col) as usize];
                    assert_eq!(t == 255, bits & (1 << col) != 0, "{c:?} at ({col}, {row})");
                }
            }
        }
    }

    #[test]
    fn text_quads_lie_inside_the_text_box() {
        let mut m = Mesh::default();
        draw_text(&mut m, [10.0, 20.0], "A b", 2, [0, 0, 0, 255]);
        let [w, h] = text_size_px("A b", 2);
        assert_eq!(m.text.len(), 12, "two glyph quads, none for the space");
        for v in &m.text {
            assert!(v.pos_px[0] >= 10.0 && v.pos_px[0] <= 10.0 + w as f32);
            assert!(v.pos_px[1] >= 20.0 && v.pos_px[1] <= 20.0 + h as f32);
        }
    }
}
