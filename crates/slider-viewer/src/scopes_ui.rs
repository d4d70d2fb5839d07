//! The window of the `scene+scopes` layout, as an egui UI (no GPU, no winit here): the
//! panel frame (scene beside scopes, drawn off-screen by
//! [`slider_render::panels::PanelRenderer`], the same pixels as `slider-twin render`)
//! in the central area; a bar at the bottom with play/pause, speed, the live run's
//! payload and push buttons, the inspector switch and a timeline with the payload
//! events; an inspector on the right (scenario, platform, controller, metrics so far);
//! the help (`h`) and messages over the frame.
//!
//! Inputs: [`UiState`] (what to show) and the pointer events the window saw. Outputs:
//! [`UiAction`]s for the app to carry out. Clicks and drags on a scope or the timeline
//! seek; they are hit-tested by the app with [`WindowLayout`] (so scripted clicks seek
//! exactly as real ones), the buttons are egui widgets. Limits: sizes are physical
//! pixels at one pixel per point (the panel frame is a picture of fixed pixel size).

use slider_render::egui::{
    self, Align2, Color32, FontId, Pos2, Rect, Stroke, UiBuilder, pos2, vec2,
};
use slider_render::frame::phase_colour;
use slider_render::panels::FrameLayout;
use slider_render::replay::Replay;
use slider_render::scopes::{CURSOR, ScopeKind, t_of_x};

/// Height of the bottom bar (px).
pub const BAR_PX: f32 = 36.0;
/// Width of the inspector (px).
pub const INSPECTOR_PX: f32 = 300.0;

/// Where the parts of the window go (px).
#[derive(Debug, Clone, PartialEq)]
pub struct WindowLayout {
    /// Window width (px).
    pub width_px: u32,
    /// Window height (px).
    pub height_px: u32,
    /// The panel frame (its top-left at whole pixels).
    pub frame: Rect,
    /// The control bar below the frame (buttons and timeline).
    pub bar: Rect,
    /// The timeline, in the bar right of the buttons.
    pub timeline: Rect,
    /// The inspector right of the frame, when shown.
    pub inspector: Option<Rect>,
}

impl WindowLayout {
    /// The layout of a `width_px` x `height_px` window; `live` leaves room for the live
    /// buttons (`payloads` of them, and a push).
    pub fn new(
        width_px: u32,
        height_px: u32,
        inspector: bool,
        live: bool,
        payloads: usize,
    ) -> Self {
        let (w, h) = (width_px as f32, height_px as f32);
        let insp_w = if inspector {
            INSPECTOR_PX.min(w * 0.4).floor()
        } else {
            0.0
        };
        let frame = Rect::from_min_max(
            Pos2::ZERO,
            pos2((w - insp_w).max(1.0), (h - BAR_PX).max(1.0)),
        );
        let bar = Rect::from_min_max(pos2(0.0, frame.max.y), pos2(w, h));
        let buttons = 4.0
            + 40.0
            + 4.0
            + 3.0 * 34.0
            + 64.0
            + if live {
                (payloads as f32 + 2.0) * 74.0
            } else {
                0.0
            }
            + 90.0;
        let timeline = Rect::from_min_max(
            pos2((buttons + 8.0).min(w - 40.0), bar.min.y + 8.0),
            pos2(w - 8.0, bar.max.y - 8.0),
        );
        let inspector =
            inspector.then(|| Rect::from_min_max(pos2(frame.max.x, 0.0), pos2(w, frame.max.y)));
        Self {
            width_px,
            height_px,
            frame,
            bar,
            timeline,
            inspector,
        }
    }

    /// Size of the panel frame (px).
    pub fn frame_size_px(&self) -> (u32, u32) {
        (self.frame.width() as u32, self.frame.height() as u32)
    }
}

/// What the window shows besides the frame.
#[derive(Debug, Clone)]
pub struct UiState {
    /// Playback time (s).
    pub t_s: f64,
    /// First and last time of the run (s).
    pub span_s: (f64, f64),
    /// Playing, not paused.
    pub playing: bool,
    /// The playback speed as shown (`1x`, `0.5x`).
    pub speed_label: String,
    /// The live run's payload names (empty for a replay).
    pub live_payloads: Vec<String>,
    /// A live run, not a replay.
    pub live: bool,
    /// A live run whose Slider has a docking interface (the release button shows).
    pub live_docking: bool,
    /// Show the help panel.
    pub help: bool,
    /// A message to show, and whether it is a warning.
    pub message: Option<(String, bool)>,
    /// The inspector's sections (title, lines); empty when it is hidden.
    pub inspector: Vec<(String, Vec<String>)>,
    /// Payload events of the run: time, phase colour index, attached.
    pub events: Vec<(f64, u8, bool)>,
}

/// What a click in the window asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum UiAction {
    /// Play or pause.
    TogglePlay,
    /// The next faster speed.
    Faster,
    /// The next slower speed.
    Slower,
    /// Live runs: attach or detach payload `k` (0-based).
    TogglePayload(usize),
    /// Live runs: push the Slider (a fixed impulse at the body origin).
    Push,
    /// Live runs: open the docking latch holding a free payload.
    Release,
    /// Show or hide the inspector.
    ToggleInspector,
    /// Show or hide the help panel.
    ToggleHelp,
}

/// The time a click at `p` asks for, if it is on a scope of the frame or on the
/// timeline.
pub fn seek_target(
    win: &WindowLayout,
    frame: &FrameLayout,
    scopes_span_s: (f64, f64),
    timeline_span_s: (f64, f64),
    p: [f64; 2],
) -> Option<f64> {
    let p = pos2(p[0] as f32, p[1] as f32);
    if win.timeline.expand(2.0).contains(p) {
        return Some(t_of_x(
            win.timeline,
            timeline_span_s.0,
            timeline_span_s.1,
            p.x,
        ));
    }
    let local = p - win.frame.min.to_vec2();
    frame
        .scopes
        .plots
        .iter()
        .find(|(_, r)| r.contains(local))
        .map(|(_, r)| t_of_x(*r, scopes_span_s.0, scopes_span_s.1, local.x))
}

/// The scope under `p` (window px), for tests and hover text.
pub fn scope_at(win: &WindowLayout, frame: &FrameLayout, p: [f64; 2]) -> Option<ScopeKind> {
    let local = pos2(p[0] as f32, p[1] as f32) - win.frame.min.to_vec2();
    frame
        .scopes
        .plots
        .iter()
        .find(|(_, r)| r.contains(local))
        .map(|(k, _)| *k)
}

/// Inspector text of a run at `t_s`: scenario, platform, controller, metrics so far.
pub fn inspector_text(replay: &Replay, t_s: f64) -> Vec<(String, Vec<String>)> {
    let s = &replay.scene;
    let k_end = replay.records.partition_point(|r| r.t_s <= t_s);
    let rows = &replay.records[..k_end];
    let n = rows.len().max(1) as f64;
    let rms = |i: usize| (rows.iter().map(|r| r.e[i] * r.e[i]).sum::<f64>() / n).sqrt();
    let out = |i: usize| rows.iter().filter(|r| r.e[i].abs() >= r.b[i]).count();
    let out_d = |i: usize| rows.iter().filter(|r| r.ed[i].abs() >= r.bd[i]).count();
    let hud = replay.hud_at(t_s);
    vec![
        (
            "scenario".into(),
            vec![
                s.scenario_name.clone(),
                format!("payloads: {}", replay.payload_names().join(", ")),
                format!("rho_ss {:.3} m", s.rho_ss_m),
            ],
        ),
        (
            "platform".into(),
            vec![
                format!(
                    "footprint {:.2} x {:.2} m",
                    s.footprint_m[0], s.footprint_m[1]
                ),
                format!(
                    "{} thrusters, {:.2} N max",
                    s.thrusters.len(),
                    s.thrust_max_n
                ),
                format!("mass now {:.3} kg", hud.mass_kg),
            ],
        ),
        ("controller".into(), vec![s.controller_name.clone()]),
        (
            "metrics so far".into(),
            vec![
                format!("rows {} of {}", rows.len(), replay.records.len()),
                format!("RMS e_x {:.4} m, e_y {:.4} m", rms(0), rms(1)),
                format!("RMS e_θ {:.4} rad", rms(2)),
                format!("ticks |e| ≥ b: x {} y {} θ {}", out(0), out(1), out(2)),
                format!(
                    "ticks |ė| ≥ b_d: x {} y {} θ {}",
                    out_d(0),
                    out_d(1),
                    out_d(2)
                ),
                format!("Δv {:.3} m/s", hud.delta_v_mps),
            ],
        ),
    ]
}

/// Draws the window's chrome: the bar, the inspector, help and message. The panel frame
/// in `win.frame` is laid into the surface before this pass, and the background is the
/// pass's clear colour (both cheaper than egui shapes).
pub fn window_ui(
    ui: &mut egui::Ui,
    win: &WindowLayout,
    st: &UiState,
    help: &[(&str, &str)],
) -> Vec<UiAction> {
    let mut actions = Vec::new();
    let painter = ui.painter().clone();
    // bottom bar
    painter.rect_filled(win.bar, 0.0, Color32::from_rgb(250, 250, 252));
    let mut x = win.bar.min.x + 4.0;
    let y = win.bar.min.y + 4.0;
    let h = BAR_PX - 8.0;
    let mut button = |ui: &mut egui::Ui, w: f32, text: &str, a: UiAction, x: &mut f32| {
        let r = Rect::from_min_size(pos2(*x, y), vec2(w, h));
        if ui.put(r, egui::Button::new(text)).clicked() {
            actions.push(a);
        }
        *x += w + 4.0;
    };
    button(
        ui,
        40.0,
        if st.playing { "❚❚" } else { "▶" },
        UiAction::TogglePlay,
        &mut x,
    );
    button(ui, 30.0, "−", UiAction::Slower, &mut x);
    painter.text(
        pos2(x + 32.0, y + h * 0.5),
        Align2::CENTER_CENTER,
        &st.speed_label,
        FontId::proportional(13.0),
        Color32::from_rgb(40, 44, 52),
    );
    x += 64.0 + 4.0;
    button(ui, 30.0, "+", UiAction::Faster, &mut x);
    if st.live {
        for (i, name) in st.live_payloads.iter().enumerate() {
            let label: String = name.chars().take(8).collect();
            button(
                ui,
                70.0,
                &format!("± {label}"),
                UiAction::TogglePayload(i),
                &mut x,
            );
        }
        button(ui, 70.0, "push", UiAction::Push, &mut x);
        if st.live_docking {
            button(ui, 70.0, "release", UiAction::Release, &mut x);
        }
    }
    button(ui, 86.0, "inspector", UiAction::ToggleInspector, &mut x);
    // timeline with events and the cursor
    let tl = win.timeline;
    painter.rect_filled(tl, 2.0, Color32::from_rgb(222, 226, 234));
    let (a, b) = st.span_s;
    let x_of = |t: f64| {
        let u = if b > a {
            ((t - a) / (b - a)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        tl.min.x + (u as f32) * tl.width()
    };
    for (t, phase, attached) in &st.events {
        let c = if *attached {
            let [r, g, b, _] = phase_colour(*phase);
            Color32::from_rgb(r, g, b)
        } else {
            Color32::from_gray(120)
        };
        let xe = x_of(*t).floor() + 0.5;
        painter.line_segment(
            [pos2(xe, tl.min.y), pos2(xe, tl.max.y)],
            Stroke::new(2.0, c),
        );
    }
    let xc = x_of(st.t_s);
    painter.rect_filled(
        Rect::from_min_max(pos2(tl.min.x, tl.min.y), pos2(xc, tl.max.y)),
        2.0,
        Color32::from_rgba_unmultiplied(120, 140, 170, 90),
    );
    painter.line_segment(
        [pos2(xc, tl.min.y - 2.0), pos2(xc, tl.max.y + 2.0)],
        Stroke::new(2.0, CURSOR),
    );
    painter.text(
        pos2(tl.max.x - 4.0, tl.center().y),
        Align2::RIGHT_CENTER,
        format!("{:.2} / {:.2} s", st.t_s, b),
        FontId::proportional(11.0),
        Color32::from_rgb(40, 44, 52),
    );
    // inspector
    if let Some(r) = win.inspector {
        painter.rect_filled(r, 0.0, Color32::from_rgb(248, 249, 251));
        ui.scope_builder(UiBuilder::new().max_rect(r.shrink(8.0)), |ui| {
            for (head, lines) in &st.inspector {
                ui.label(egui::RichText::new(head).strong().size(13.0));
                for l in lines {
                    ui.label(egui::RichText::new(l).size(11.5));
                }
                ui.add_space(6.0);
            }
        });
    }
    // help and message over the frame
    if st.help {
        let r = Rect::from_min_size(
            win.frame.min + vec2(16.0, 16.0),
            vec2(330.0, 22.0 + 16.0 * help.len() as f32),
        );
        painter.rect_filled(r, 4.0, Color32::from_rgba_unmultiplied(20, 24, 32, 225));
        for (i, (k, what)) in help.iter().enumerate() {
            let yy = r.min.y + 10.0 + 16.0 * i as f32;
            painter.text(
                pos2(r.min.x + 10.0, yy),
                Align2::LEFT_TOP,
                *k,
                FontId::proportional(12.0),
                Color32::WHITE,
            );
            painter.text(
                pos2(r.min.x + 110.0, yy),
                Align2::LEFT_TOP,
                *what,
                FontId::proportional(12.0),
                Color32::from_gray(220),
            );
        }
    }
    if let Some((m, warn)) = &st.message {
        // In the bar (over the timeline's right end), never over the frame.
        let g = painter.layout_no_wrap(m.clone(), FontId::proportional(12.0), Color32::WHITE);
        let size = vec2(g.size().x.min(tl.width() - 8.0) + 12.0, tl.height());
        let r = Rect::from_min_size(pos2(tl.max.x - size.x, tl.min.y), size);
        let c = if *warn {
            Color32::from_rgb(170, 40, 40)
        } else {
            Color32::from_rgb(40, 48, 64)
        };
        painter.rect_filled(r, 2.0, c);
        painter.with_clip_rect(r).galley(
            pos2(r.min.x + 6.0, r.center().y - g.size().y * 0.5),
            g,
            Color32::WHITE,
        );
    }
    actions
}
