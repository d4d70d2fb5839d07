//! The viewer's own drawing around the frame, as a render [`Overlay`]: the timeline bar
//! at the bottom (status line and a track to click or drag), the help panel, a message
//! top-right and the arrow of a mouse push. Also the timeline's hit test.

use super::camera::Layout;
use super::input::HELP;
use super::playback::Status;
use slider_render::frame::{Overlay, OverlayLine, OverlayRect, OverlayText, Rgba8};

mod ink {
    use super::Rgba8;
    pub const PANEL: Rgba8 = [250, 251, 253, 255];
    /// See-through, so the Slider stays visible under the help.
    pub const HELP_PANEL: Rgba8 = [250, 251, 253, 220];
    pub const PANEL_EDGE: Rgba8 = [150, 156, 168, 255];
    pub const TEXT: Rgba8 = [24, 27, 36, 255];
    pub const DIM: Rgba8 = [96, 102, 116, 255];
    pub const TRACK: Rgba8 = [226, 229, 235, 255];
    pub const KNOWN: Rgba8 = [190, 197, 209, 255];
    pub const PLAYED: Rgba8 = [31, 90, 200, 255];
    pub const KNOB: Rgba8 = [24, 27, 36, 255];
    pub const TICK: Rgba8 = [130, 136, 150, 255];
    pub const ALERT: Rgba8 = [190, 30, 30, 255];
    pub const PUSH: Rgba8 = [230, 80, 20, 255];
}

/// Where the timeline bar and its track are (px).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timeline {
    /// The whole bar (clicks anywhere in it scrub): `[x0, y0, x1, y1]`.
    pub bar: [f64; 4],
    /// The track: `[x0, y0, x1, y1]`.
    pub track: [f64; 4],
    /// Top-left of the status text.
    pub text_at: [f64; 2],
}

impl Timeline {
    /// The bar along the bottom of a window of `layout`.
    pub fn new(layout: &Layout) -> Self {
        let (w, h) = (f64::from(layout.width_px), f64::from(layout.height_px));
        let ts = f64::from(layout.text_scale());
        let top = h - layout.bar_height_px();
        let x0 = layout.bar_left_px().min(0.5 * w);
        let x1 = (w - 8.0).max(x0 + 1.0);
        let pad = 10.0;
        let track_y0 = top + 6.0 + 8.0 * ts + 8.0;
        Self {
            bar: [x0, top, x1, h - 2.0],
            track: [
                x0 + pad,
                track_y0,
                (x1 - pad).max(x0 + pad + 1.0),
                track_y0 + 10.0,
            ],
            text_at: [x0 + pad, top + 6.0],
        }
    }

    /// Whether pixel `p_px` is on the bar.
    pub fn contains(&self, p_px: [f64; 2]) -> bool {
        let [x0, y0, x1, y1] = self.bar;
        (x0..=x1).contains(&p_px[0]) && (y0..=y1).contains(&p_px[1])
    }

    /// The time (s) at pixel column `x_px` of the track, clamped to `span_s`.
    pub fn time_at(&self, x_px: f64, span_s: (f64, f64)) -> f64 {
        let [x0, _, x1, _] = self.track;
        let u = ((x_px - x0) / (x1 - x0)).clamp(0.0, 1.0);
        span_s.0 + u * (span_s.1 - span_s.0)
    }

    /// The pixel column of time `t_s` on the track.
    pub fn x_of(&self, t_s: f64, span_s: (f64, f64)) -> f64 {
        let [x0, _, x1, _] = self.track;
        let len = span_s.1 - span_s.0;
        let u = if len > 0.0 {
            ((t_s - span_s.0) / len).clamp(0.0, 1.0)
        } else {
            1.0
        };
        x0 + u * (x1 - x0)
    }
}

fn rect(o: &mut Overlay, r: [f64; 4], fill: Rgba8, edge: Option<Rgba8>) {
    o.rects.push(OverlayRect {
        min_px: [r[0] as f32, r[1] as f32],
        max_px: [r[2] as f32, r[3] as f32],
        fill,
        edge,
    });
}

fn text(o: &mut Overlay, at: [f64; 2], s: impl Into<String>, scale: u32, colour: Rgba8) {
    o.texts.push(OverlayText {
        origin_px: [at[0] as f32, at[1] as f32],
        text: s.into(),
        scale,
        colour,
    });
}

/// A speed as shown: `0.1x`, `1x`, `2.5x`, `50x`.
pub fn speed_label(speed: f64) -> String {
    if (speed - speed.round()).abs() < 1e-9 {
        format!("{speed:.0}x")
    } else {
        format!("{speed:.1}x")
    }
}

/// The status line of the bar.
pub fn status_line(s: &Status, following: bool) -> String {
    let mut line = format!(
        "{} {}  t {:.2} / {:.2} s",
        if s.playing { "PLAY " } else { "PAUSE" },
        speed_label(s.speed),
        s.t_s,
        s.span_s.1
    );
    match &s.live {
        Some(l) => {
            line += &format!("  live {}/{}", l.ticks, l.n_ticks);
            if l.stopped.is_some() {
                line += " STOPPED";
            } else if l.done {
                line += " done";
            }
            if l.manual_inputs > 0 {
                line += &format!(", {} by hand", l.manual_inputs);
            }
        }
        None => line += "  replay",
    }
    if s.behind {
        line += "  (sim behind)";
    }
    if following {
        line += "  follow";
    }
    line
}

/// Shown at the right end of the status row when there is room.
pub const HELP_HINT: &str = "h: help";

/// A "nice" tick interval (s) for `span_s` on `track_px` pixels: ticks at least ~60 px
/// apart.
fn tick_interval(span_s: f64, track_px: f64) -> f64 {
    for step in [
        0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 30.0, 60.0, 120.0, 300.0, 600.0,
    ] {
        if span_s / step * 60.0 <= track_px {
            return step;
        }
    }
    3600.0
}

/// Everything the viewer draws over the frame.
pub struct ChromeInput<'a> {
    /// The window's layout.
    pub layout: Layout,
    /// Playback time, span, speed and state.
    pub status: &'a Status,
    /// The camera follows the Slider.
    pub following: bool,
    /// Draw the help panel.
    pub help: bool,
    /// A message for the top-right corner (a screenshot's file, an event), and whether
    /// it is a warning.
    pub message: Option<(&'a str, bool)>,
    /// A push being dragged: from, to (px), and its impulse (N s) for the label.
    pub push: Option<([f64; 2], [f64; 2], f64)>,
}

/// Builds the overlay.
pub fn overlay(c: &ChromeInput<'_>) -> Overlay {
    let mut o = Overlay::default();
    let ts = c.layout.text_scale();
    let glyph = f64::from(8 * ts);
    let (w, _h) = (f64::from(c.layout.width_px), f64::from(c.layout.height_px));
    let tl = Timeline::new(&c.layout);
    let s = c.status;

    // The bar: panel, status text, track with what is known, played, ticks, knob.
    rect(&mut o, tl.bar, ink::PANEL, Some(ink::PANEL_EDGE));
    let line = status_line(s, c.following);
    let max_chars = ((tl.bar[2] - tl.text_at[0] - 6.0) / glyph).max(0.0) as usize;
    let n = line.chars().count();
    text(
        &mut o,
        tl.text_at,
        line.chars().take(max_chars).collect::<String>(),
        ts,
        ink::TEXT,
    );
    if !c.help && n + 3 + HELP_HINT.len() <= max_chars {
        let x = tl.bar[2] - 10.0 - HELP_HINT.len() as f64 * glyph;
        text(&mut o, [x, tl.text_at[1]], HELP_HINT, ts, ink::DIM);
    }
    let [tx0, ty0, tx1, ty1] = tl.track;
    rect(&mut o, tl.track, ink::TRACK, Some(ink::PANEL_EDGE));
    let known_x = tl.x_of(s.known_until_s, s.span_s);
    if s.live.is_some() {
        rect(&mut o, [tx0, ty0, known_x, ty1], ink::KNOWN, None);
    }
    let t_x = tl.x_of(s.t_s, s.span_s);
    rect(&mut o, [tx0, ty0 + 2.0, t_x, ty1 - 2.0], ink::PLAYED, None);
    let len = s.span_s.1 - s.span_s.0;
    if len > 0.0 {
        let step = tick_interval(len, tx1 - tx0);
        let mut k = (s.span_s.0 / step).ceil();
        while k * step <= s.span_s.1 + 1e-9 {
            let x = tl.x_of(k * step, s.span_s);
            rect(&mut o, [x - 0.5, ty1, x + 0.5, ty1 + 3.0], ink::TICK, None);
            k += 1.0;
        }
    }
    rect(
        &mut o,
        [t_x - 3.0, ty0 - 4.0, t_x + 3.0, ty1 + 4.0],
        ink::KNOB,
        None,
    );

    // The help panel, top-right.
    let mut help_bottom = 0.0;
    if c.help {
        let key_w = HELP.iter().map(|(k, _)| k.len()).max().unwrap_or(0) + 2;
        let rows: Vec<(String, &str)> = HELP
            .iter()
            .map(|(k, what)| (format!("{k:<key_w$}"), *what))
            .collect();
        let title = "keys (h hides this)";
        let chars = rows
            .iter()
            .map(|(k, what)| k.len() + what.len())
            .max()
            .unwrap_or(0)
            .max(title.len());
        let line_h = glyph * 1.4;
        let pad = 12.0;
        let pw = chars as f64 * glyph + 2.0 * pad;
        let ph = (rows.len() + 1) as f64 * line_h + 2.0 * pad;
        let x0 = (w - pw - 16.0).max(8.0);
        let y0 = 16.0;
        help_bottom = y0 + ph;
        rect(
            &mut o,
            [x0, y0, x0 + pw, y0 + ph],
            ink::HELP_PANEL,
            Some(ink::PANEL_EDGE),
        );
        text(&mut o, [x0 + pad, y0 + pad], title, ts, ink::DIM);
        for (i, (k, what)) in rows.iter().enumerate() {
            let y = y0 + pad + (i + 1) as f64 * line_h;
            text(&mut o, [x0 + pad, y], k.clone(), ts, ink::PLAYED);
            text(
                &mut o,
                [x0 + pad + k.len() as f64 * glyph, y],
                *what,
                ts,
                ink::TEXT,
            );
        }
    }

    // A message top-right (below the help when it is shown), cut to the window.
    if let Some((msg, warn)) = c.message {
        let chars = ((w - 56.0) / glyph).max(4.0) as usize;
        let msg: String = if msg.chars().count() > chars {
            let mut m: String = msg.chars().take(chars - 3).collect();
            m.push_str("...");
            m
        } else {
            msg.to_string()
        };
        let mw = msg.chars().count() as f64 * glyph;
        let y = help_bottom + 16.0 + 6.0;
        let x = (w - 16.0 - 8.0 - mw).max(8.0);
        rect(
            &mut o,
            [x - 8.0, y - 6.0, x + mw + 8.0, y + glyph + 6.0],
            ink::PANEL,
            Some(if warn { ink::ALERT } else { ink::PANEL_EDGE }),
        );
        text(
            &mut o,
            [x, y],
            msg,
            ts,
            if warn { ink::ALERT } else { ink::TEXT },
        );
    }

    // A push being dragged.
    if let Some((from, to, impulse)) = c.push {
        o.lines.push(OverlayLine {
            from_px: [from[0] as f32, from[1] as f32],
            to_px: [to[0] as f32, to[1] as f32],
            width_px: 3.0 * c.layout.scale_factor as f32,
            colour: ink::PUSH,
            arrow: true,
        });
        text(
            &mut o,
            [to[0] + 10.0, to[1] - glyph - 4.0],
            format!("{impulse:.3} N s"),
            ts,
            ink::PUSH,
        );
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    fn status() -> Status {
        Status {
            t_s: 30.0,
            playing: true,
            speed: 0.5,
            span_s: (0.0, 60.0),
            known_until_s: 40.0,
            behind: false,
            live: None,
        }
    }

    #[test]
    fn timeline_maps_pixels_to_times_and_back() {
        let l = Layout::new(1280, 720, 1.0);
        let tl = Timeline::new(&l);
        let span = (0.0, 60.0);
        for t in [0.0, 12.5, 60.0] {
            assert!((tl.time_at(tl.x_of(t, span), span) - t).abs() < 1e-9);
        }
        assert_eq!(tl.time_at(-100.0, span), 0.0);
        assert_eq!(tl.time_at(1e6, span), 60.0);
        assert!(tl.contains([800.0, 710.0]));
        assert!(!tl.contains([800.0, 300.0]));
        assert!(tl.bar[1] >= 720.0 - l.bar_height_px() - 1e-9);
    }

    #[test]
    fn overlay_is_valid_with_everything_on_and_tiny_windows() {
        for (w, h, sf) in [(1280, 720, 1.0), (64, 48, 1.0), (2560, 1440, 2.0)] {
            let st = status();
            let o = overlay(&ChromeInput {
                layout: Layout::new(w, h, sf),
                status: &st,
                following: true,
                help: true,
                message: Some(("screenshot saved", false)),
                push: Some(([10.0, 10.0], [50.0, 30.0], 0.1)),
            });
            o.validate().unwrap();
            assert!(!o.texts.is_empty() && !o.lines.is_empty());
        }
    }

    #[test]
    fn status_line_says_what_plays() {
        let mut st = status();
        assert!(status_line(&st, false).starts_with("PLAY  0.5x  t 30.00 / 60.00 s  replay"));
        st.playing = false;
        st.speed = 50.0;
        st.behind = true;
        st.live = Some(super::super::playback::LiveStatus {
            ticks: 400,
            n_ticks: 600,
            done: false,
            manual_inputs: 2,
            stopped: None,
        });
        let s = status_line(&st, true);
        assert!(s.starts_with("PAUSE 50x"), "{s}");
        assert!(
            s.contains("live 400/600, 2 by hand  (sim behind)  follow"),
            "{s}"
        );
    }
}
