//! What the report and the sweeps write for people to read, one implementation of each:
//!
//! - [`doc`]: a document as a list of blocks (headings, text, tables, figures, code),
//!   written as Markdown and as self-contained HTML; [`doc::markdown_table`] is the one
//!   Markdown table writer.
//! - [`plot`]: the figure style: a small figure model (panels of lines, bands, markers,
//!   rectangles, dots, text) drawn with plotters into SVG and PNG with DejaVu Sans from
//!   `assets/fonts/` (compiled in, no system font), with each panel's data-to-pixel
//!   transform.
//!
//! Inputs are the caller's numbers and text; nothing here knows the twin. Figures refuse
//! non-finite coordinates ([`plot::PlotError::NonFinite`]) instead of drawing them.

#![warn(missing_docs)]

pub mod doc;
pub mod plot;
