//! The one typeface of every picture's real text: DejaVu Sans from `assets/fonts/`
//! (its licence is there), compiled in, given to egui's font system for the scope
//! panels and the HUD of the `scene+scopes` layout.
//!
//! Inputs: none. Output: [`font_definitions`], with DejaVu Sans as both egui's
//! proportional and monospace family and no other font, so text never depends on the
//! machine's fonts (egui's own default fonts are not compiled in). Limits: characters
//! outside DejaVu Sans show as egui's replacement glyph.

/// DejaVu Sans, the font file shipped in `assets/fonts/`.
pub const DEJAVU_SANS_TTF: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// egui font definitions with DejaVu Sans for every family.
pub fn font_definitions() -> egui::FontDefinitions {
    let mut defs = egui::FontDefinitions::empty();
    defs.font_data.insert(
        "DejaVuSans".to_string(),
        std::sync::Arc::new(egui::FontData::from_static(DEJAVU_SANS_TTF)),
    );
    for family in [egui::FontFamily::Proportional, egui::FontFamily::Monospace] {
        defs.families.insert(family, vec!["DejaVuSans".to_string()]);
    }
    defs
}
