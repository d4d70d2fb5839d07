//! CPU tessellation into coloured triangles in pixel coordinates.
//!
//! Everything the renderer draws ends up here as a triangle list of [`Vertex`]es:
//! lines are quads of a width in pixels (so their width does not change with zoom),
//! polylines are mitred strips (no gaps, no overlaps at joints, so translucent lines
//! blend evenly), circles are closed polylines, dotted circles are short arcs, fills are
//! triangle fans of convex polygons. Pure arithmetic on `f32`: the same input gives the
//! same vertices, bit for bit.

use super::frame::Rgba8;
use bytemuck::{Pod, Zeroable};
use std::f32::consts::TAU;

/// One vertex: position in pixels (x right, y down, origin top-left) and sRGB colour.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct Vertex {
    /// Position (px, x right, y down).
    pub pos_px: [f32; 2],
    /// sRGB colour, straight alpha.
    pub colour: Rgba8,
}

/// A point in pixels.
pub type P = [f32; 2];

fn sub(a: P, b: P) -> P {
    [a[0] - b[0], a[1] - b[1]]
}
fn add(a: P, b: P) -> P {
    [a[0] + b[0], a[1] + b[1]]
}
fn scale(a: P, s: f32) -> P {
    [a[0] * s, a[1] * s]
}
fn dot(a: P, b: P) -> f32 {
    a[0] * b[0] + a[1] * b[1]
}
fn len(a: P) -> f32 {
    a[0].hypot(a[1])
}
/// Left normal (unit) of a non-zero direction.
fn normal(d: P) -> P {
    let l = len(d);
    [-d[1] / l, d[0] / l]
}

/// Longest miter, in half-widths, before a sharp corner is cut short.
const MITER_LIMIT: f32 = 4.0;

/// One vertex of a text quad: position in pixels, atlas coordinates, sRGB colour.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct TextVertex {
    /// Position (px, x right, y down).
    pub pos_px: [f32; 2],
    /// Glyph atlas coordinates, 0 to 1.
    pub uv: [f32; 2],
    /// sRGB colour, straight alpha.
    pub colour: Rgba8,
}

/// A growing triangle list of coloured shapes, and the text quads drawn over them.
#[derive(Debug, Default, Clone)]
pub struct Mesh {
    /// Triangles, three vertices each, in drawing order.
    pub vertices: Vec<Vertex>,
    /// Text is drawn after all shapes (it is always the top layer).
    pub text: Vec<TextVertex>,
}

/// A run of consecutive triangles that are all opaque or all translucent: opaque ones
/// can be drawn without blending (the same picture, faster on software rasterisers).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Run {
    /// Vertex range.
    pub start: u32,
    /// One past its last vertex.
    pub end: u32,
    /// Every triangle of the run has alpha 255 at all corners.
    pub opaque: bool,
}

impl Mesh {
    /// Removes every shape and text quad, keeping the allocations.
    pub fn clear(&mut self) {
        self.vertices.clear();
        self.text.clear();
    }

    /// No shapes and no text.
    pub fn is_empty(&self) -> bool {
        self.vertices.is_empty() && self.text.is_empty()
    }

    /// Splits the triangle list into runs by opacity, in drawing order, appending to
    /// `runs` (cleared first). A triangle is opaque when its three corners have alpha 255.
    pub fn runs(&self, runs: &mut Vec<Run>) {
        runs.clear();
        for (t, tri) in self.vertices.chunks_exact(3).enumerate() {
            let opaque = tri.iter().all(|v| v.colour[3] == 255);
            let (start, end) = (3 * t as u32, 3 * t as u32 + 3);
            match runs.last_mut() {
                Some(r) if r.opaque == opaque => r.end = end,
                _ => runs.push(Run { start, end, opaque }),
            }
        }
    }

    /// A triangle of one colour.
    pub fn tri(&mut self, a: P, b: P, c: P, colour: Rgba8) {
        self.tri3(a, b, c, [colour; 3]);
    }

    /// A triangle with one colour per corner (interpolated).
    pub fn tri3(&mut self, a: P, b: P, c: P, colours: [Rgba8; 3]) {
        self.vertices.extend_from_slice(&[
            Vertex {
                pos_px: a,
                colour: colours[0],
            },
            Vertex {
                pos_px: b,
                colour: colours[1],
            },
            Vertex {
                pos_px: c,
                colour: colours[2],
            },
        ]);
    }

    /// A quad `a b c d` in order around its edge.
    pub fn quad(&mut self, a: P, b: P, c: P, d: P, colour: Rgba8) {
        self.tri(a, b, c, colour);
        self.tri(a, c, d, colour);
    }

    /// An axis-aligned rectangle from `min` to `max` (px).
    pub fn rect(&mut self, min: P, max: P, colour: Rgba8) {
        self.quad(min, [max[0], min[1]], max, [min[0], max[1]], colour);
    }

    /// A filled convex polygon (triangle fan from the first point).
    pub fn convex(&mut self, pts: &[P], colour: Rgba8) {
        for i in 1..pts.len().saturating_sub(1) {
            self.tri(pts[0], pts[i], pts[i + 1], colour);
        }
    }

    /// A filled disk of radius `r` px.
    pub fn disk(&mut self, c: P, r: f32, colour: Rgba8) {
        let pts = circle_points(c, r, 0.0, TAU);
        for i in 0..pts.len() {
            self.tri(c, pts[i], pts[(i + 1) % pts.len()], colour);
        }
    }

    /// A straight line of `width` px.
    pub fn line(&mut self, a: P, b: P, width: f32, colour: Rgba8) {
        self.polyline(&[a, b], width, false, |_| colour);
    }

    /// A mitred polyline of `width` px; `colour_of(i)` colours the segment from point `i`
    /// to point `i + 1`. Points closer than 1e-3 px to the previous one are dropped.
    pub fn polyline(
        &mut self,
        pts: &[P],
        width: f32,
        closed: bool,
        colour_of: impl Fn(usize) -> Rgba8,
    ) {
        // Keep the original index of each point so colours follow the caller's numbering.
        let mut kept: Vec<(usize, P)> = Vec::with_capacity(pts.len());
        for (i, &p) in pts.iter().enumerate() {
            if kept.last().is_none_or(|&(_, q)| len(sub(p, q)) > 1e-3) {
                kept.push((i, p));
            }
        }
        if closed && kept.len() > 2 && len(sub(kept[0].1, kept[kept.len() - 1].1)) <= 1e-3 {
            kept.pop();
        }
        let n = kept.len();
        if n < 2 {
            return;
        }
        let hw = 0.5 * width;
        // Offset of the left edge from each point.
        let offsets: Vec<P> = (0..n)
            .map(|i| {
                let prev = if i > 0 {
                    Some(kept[i - 1].1)
                } else if closed {
                    Some(kept[n - 1].1)
                } else {
                    None
                };
                let next = if i + 1 < n {
                    Some(kept[i + 1].1)
                } else if closed {
                    Some(kept[0].1)
                } else {
                    None
                };
                let p = kept[i].1;
                match (prev, next) {
                    (Some(a), Some(b)) => {
                        let n0 = normal(sub(p, a));
                        let n1 = normal(sub(b, p));
                        let m = add(n0, n1);
                        let ml = len(m);
                        if ml < 1e-6 {
                            // The line turns back on itself: use the incoming normal.
                            scale(n0, hw)
                        } else {
                            let m = scale(m, 1.0 / ml);
                            let k = (hw / dot(m, n1).max(1.0 / MITER_LIMIT)).min(hw * MITER_LIMIT);
                            scale(m, k)
                        }
                    }
                    (None, Some(b)) => scale(normal(sub(b, p)), hw),
                    (Some(a), None) => scale(normal(sub(p, a)), hw),
                    (None, None) => [0.0, 0.0],
                }
            })
            .collect();
        let segments = if closed { n } else { n - 1 };
        for s in 0..segments {
            let (i, j) = (s, (s + 1) % n);
            let (pi, pj) = (kept[i].1, kept[j].1);
            let colour = colour_of(kept[i].0);
            self.quad(
                add(pi, offsets[i]),
                sub(pi, offsets[i]),
                sub(pj, offsets[j]),
                add(pj, offsets[j]),
                colour,
            );
        }
    }

    /// A circle outline of radius `r` px and line `width` px.
    pub fn circle(&mut self, c: P, r: f32, width: f32, colour: Rgba8) {
        let pts = circle_points(c, r, 0.0, TAU);
        self.polyline(&pts, width, true, |_| colour);
    }

    /// A dotted circle: arcs of about `dash_px` separated by gaps of about `gap_px`,
    /// a whole number of them around the circle so the pattern closes evenly.
    pub fn dotted_circle(
        &mut self,
        c: P,
        r: f32,
        width: f32,
        dash_px: f32,
        gap_px: f32,
        colour: Rgba8,
    ) {
        let circumference = TAU * r;
        let count = (circumference / (dash_px + gap_px))
            .round()
            .clamp(4.0, 720.0) as usize;
        let period = TAU / count as f32;
        let dash = period * dash_px / (dash_px + gap_px);
        for k in 0..count {
            let a0 = k as f32 * period;
            let steps = ((dash * r / 3.0).ceil() as usize).clamp(1, 16);
            let pts: Vec<P> = (0..=steps)
                .map(|s| {
                    let a = a0 + dash * s as f32 / steps as f32;
                    [c[0] + r * a.cos(), c[1] + r * a.sin()]
                })
                .collect();
            self.polyline(&pts, width, false, |_| colour);
        }
    }
}

/// Points on a circle of radius `r` from angle `a0` over `sweep` rad, about 3 px apart
/// (24..=720 points for a whole turn). For a whole turn the end point is not repeated.
pub fn circle_points(c: P, r: f32, a0: f32, sweep: f32) -> Vec<P> {
    let whole = (sweep - TAU).abs() < 1e-6;
    let n = ((sweep.abs() * r / 3.0).ceil() as usize).clamp(if whole { 24 } else { 2 }, 720);
    let count = if whole { n } else { n + 1 };
    (0..count)
        .map(|i| {
            let a = a0 + sweep * i as f32 / n as f32;
            [c[0] + r * a.cos(), c[1] + r * a.sin()]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_line_is_one_quad_of_the_right_width() {
        let mut m = Mesh::default();
        m.line([0.0, 0.0], [10.0, 0.0], 2.0, [0, 0, 0, 255]);
        assert_eq!(m.vertices.len(), 6);
        let ys: Vec<f32> = m.vertices.iter().map(|v| v.pos_px[1]).collect();
        assert!(ys.iter().all(|y| (y.abs() - 1.0).abs() < 1e-6));
    }

    #[test]
    fn right_angle_miter_reaches_the_corner_of_the_outline() {
        let mut m = Mesh::default();
        m.polyline(&[[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]], 2.0, false, |_| {
            [0; 4]
        });
        // Segment 0's far end sits at the miter point (11, -1) or (9, 1).
        let far: Vec<P> = m.vertices[..6].iter().map(|v| v.pos_px).collect();
        assert!(
            far.iter()
                .any(|p| (p[0] - 11.0).abs() < 1e-5 && (p[1] + 1.0).abs() < 1e-5)
        );
        assert!(
            far.iter()
                .any(|p| (p[0] - 9.0).abs() < 1e-5 && (p[1] - 1.0).abs() < 1e-5)
        );
    }

    #[test]
    fn runs_split_by_opacity_in_order() {
        let mut m = Mesh::default();
        m.tri([0.0; 2], [1.0, 0.0], [0.0, 1.0], [0, 0, 0, 255]);
        m.tri([0.0; 2], [1.0, 0.0], [0.0, 1.0], [0, 0, 0, 255]);
        m.tri([0.0; 2], [1.0, 0.0], [0.0, 1.0], [0, 0, 0, 10]);
        m.tri3(
            [0.0; 2],
            [1.0, 0.0],
            [0.0, 1.0],
            [[0, 0, 0, 255], [0, 0, 0, 255], [0, 0, 0, 0]],
        );
        m.tri([0.0; 2], [1.0, 0.0], [0.0, 1.0], [0, 0, 0, 255]);
        let mut runs = Vec::new();
        m.runs(&mut runs);
        let ends: Vec<(u32, u32, bool)> = runs.iter().map(|r| (r.start, r.end, r.opaque)).collect();
        assert_eq!(ends, vec![(0, 6, true), (6, 12, false), (12, 15, true)]);
    }

    #[test]
    fn duplicate_points_make_no_degenerate_segments() {
        let mut m = Mesh::default();
        m.polyline(&[[0.0, 0.0], [0.0, 0.0], [5.0, 0.0]], 1.0, false, |_| {
            [0; 4]
        });
        assert_eq!(m.vertices.len(), 6);
        assert!(
            m.vertices
                .iter()
                .all(|v| v.pos_px.iter().all(|c| c.is_finite()))
        );
    }
}
