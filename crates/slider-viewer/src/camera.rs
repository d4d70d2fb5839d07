//! The window's camera and layout: where the table goes in a window of any size and
//! scale factor, zoom about the cursor, pan, follow; and the pixel sizes of the viewer's
//! own chrome (the timeline bar at the bottom).
//!
//! The renderer is always given a [`Camera::Fixed`] computed here, so the picture and the
//! viewer's hit tests (timeline, pushes) use one mapping, [`View`].

use slider_render::frame::{Camera, SceneStatic, View};

/// Logical-pixel sizes of the layout; multiplied by the window's scale factor.
mod logical {
    /// Around the table.
    pub const MARGIN: f64 = 24.0;
    /// The HUD strip left of the table (as the off-screen default camera).
    pub const LEFT_PANEL: f64 = 400.0;
}

/// Most and least metres per pixel the zoom allows.
pub const ZOOM_RANGE_M_PER_PX: (f64, f64) = (2e-4, 0.05);
/// Zoom factor per wheel line.
pub const ZOOM_PER_LINE: f64 = 1.2;

/// Pixel layout of a window: its size, scale factor and the derived sizes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Layout {
    /// Window width (physical px), at least 1.
    pub width_px: u32,
    /// Window height (physical px), at least 1.
    pub height_px: u32,
    /// Physical pixels per logical pixel (1 when the window reports none).
    pub scale_factor: f64,
}

impl Layout {
    /// A layout; a zero size becomes 1 and a non-positive or non-finite scale factor 1.
    pub fn new(width_px: u32, height_px: u32, scale_factor: f64) -> Self {
        let scale_factor = if scale_factor.is_finite() && scale_factor > 0.0 {
            scale_factor
        } else {
            1.0
        };
        Self {
            width_px: width_px.max(1),
            height_px: height_px.max(1),
            scale_factor,
        }
    }

    /// Font scale of the HUD and the chrome: 2 at scale factor 1 (16 px glyphs), growing
    /// with the scale factor, 1..=8.
    pub fn text_scale(&self) -> u32 {
        (2.0 * self.scale_factor).round().clamp(1.0, 8.0) as u32
    }

    /// Height of the timeline bar (px): the chrome's text line and the track, kept below
    /// the renderer's legend (which sits above its scale bar, bottom-left).
    pub fn bar_height_px(&self) -> f64 {
        f64::from(8 * self.text_scale()) + 34.0
    }

    /// Left edge of the timeline bar (px): right of the renderer's scale bar.
    pub fn bar_left_px(&self) -> f64 {
        let label_px = f64::from(6 * 8 * self.text_scale());
        (200.0f64).max(20.0 + label_px) + 24.0
    }

    /// Margin around the table when fitted (px): 24 logical pixels.
    pub fn margin_px(&self) -> f64 {
        logical::MARGIN * self.scale_factor
    }

    /// Width of the HUD strip left of the fitted table (px): 400 logical pixels.
    pub fn left_panel_px(&self) -> f64 {
        logical::LEFT_PANEL * self.scale_factor
    }
}

/// How the camera moves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Mode {
    /// The whole table fits the window (above the timeline, right of the HUD strip);
    /// follows resizes.
    Fit,
    /// The Slider stays at the centre of the picture area.
    Follow {
        /// Zoom (m per px).
        metres_per_px: f64,
    },
    /// Where the user zoomed and panned to.
    Free {
        /// World point at the centre of the picture area (m).
        centre_in_world_m: [f64; 2],
        /// Zoom (m per px).
        metres_per_px: f64,
    },
}

/// The viewer's camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViewCamera {
    /// How it moves now.
    pub mode: Mode,
}

impl Default for ViewCamera {
    fn default() -> Self {
        Self { mode: Mode::Fit }
    }
}

/// Centre (m) and metres per pixel that fit the table into the window above the
/// timeline bar and right of the HUD strip: [`Camera::FitTable`] on the part of the
/// window above the bar.
pub fn fit(scene: &SceneStatic, layout: &Layout) -> ([f64; 2], f64) {
    let bar = layout.bar_height_px();
    let above = (f64::from(layout.height_px) - bar).max(1.0);
    let cam = Camera::FitTable {
        margin_px: layout.margin_px(),
        left_panel_px: layout.left_panel_px(),
    };
    let v = View::new(&cam, scene, [0.0, 0.0], layout.width_px, above as u32);
    // That frame's centre is bar/2 px above the window's centre.
    let centre = [
        v.centre_in_world_m[0],
        v.centre_in_world_m[1] - 0.5 * bar * v.metres_per_px,
    ];
    (centre, v.metres_per_px)
}

/// The [`View`] the viewer draws a window of `layout` with in [`Mode::Fit`] (the default
/// camera): what a test needs to find the Slider in a screenshot.
pub fn fit_view(scene: &SceneStatic, layout: &Layout) -> View {
    let (centre_in_world_m, metres_per_px) = fit(scene, layout);
    View {
        width_px: layout.width_px,
        height_px: layout.height_px,
        centre_in_world_m,
        metres_per_px,
    }
}

impl ViewCamera {
    /// Centre (m) and metres per pixel now, the Slider at `slider_in_world_m`.
    fn centre_and_scale(
        &self,
        scene: &SceneStatic,
        layout: &Layout,
        slider_in_world_m: [f64; 2],
    ) -> ([f64; 2], f64) {
        match self.mode {
            Mode::Fit => fit(scene, layout),
            Mode::Follow { metres_per_px } => {
                // The Slider at the centre of the area above the bar.
                let lift = 0.5 * layout.bar_height_px() * metres_per_px;
                (
                    [slider_in_world_m[0], slider_in_world_m[1] - lift],
                    metres_per_px,
                )
            }
            Mode::Free {
                centre_in_world_m,
                metres_per_px,
            } => (centre_in_world_m, metres_per_px),
        }
    }

    /// The renderer's camera for this frame.
    pub fn camera(
        &self,
        scene: &SceneStatic,
        layout: &Layout,
        slider_in_world_m: [f64; 2],
    ) -> Camera {
        let (centre_in_world_m, metres_per_px) =
            self.centre_and_scale(scene, layout, slider_in_world_m);
        Camera::Fixed {
            centre_in_world_m,
            metres_per_px,
        }
    }

    /// The world-to-pixel mapping of this frame.
    pub fn view(&self, scene: &SceneStatic, layout: &Layout, slider_in_world_m: [f64; 2]) -> View {
        let (centre_in_world_m, metres_per_px) =
            self.centre_and_scale(scene, layout, slider_in_world_m);
        View {
            width_px: layout.width_px,
            height_px: layout.height_px,
            centre_in_world_m,
            metres_per_px,
        }
    }

    /// Zooms by `lines` wheel lines (positive: in) keeping the world point under
    /// `cursor_px` in place (follow mode zooms about the Slider).
    pub fn zoom(
        &mut self,
        scene: &SceneStatic,
        layout: &Layout,
        slider_in_world_m: [f64; 2],
        lines: f64,
        cursor_px: [f64; 2],
    ) {
        if !lines.is_finite() || lines == 0.0 {
            return;
        }
        let view = self.view(scene, layout, slider_in_world_m);
        let mpp = (view.metres_per_px * ZOOM_PER_LINE.powf(-lines))
            .clamp(ZOOM_RANGE_M_PER_PX.0, ZOOM_RANGE_M_PER_PX.1);
        match &mut self.mode {
            Mode::Follow { metres_per_px } => *metres_per_px = mpp,
            _ => {
                let p = px_to_world(&view, cursor_px);
                let (w, h) = (f64::from(layout.width_px), f64::from(layout.height_px));
                let centre = [
                    p[0] - (cursor_px[0] - 0.5 * w) * mpp,
                    p[1] + (cursor_px[1] - 0.5 * h) * mpp,
                ];
                self.mode = Mode::Free {
                    centre_in_world_m: centre,
                    metres_per_px: mpp,
                };
            }
        }
    }

    /// Moves the picture by `delta_px` (the content follows the mouse). Panning while
    /// following stops following.
    pub fn pan(
        &mut self,
        scene: &SceneStatic,
        layout: &Layout,
        slider_in_world_m: [f64; 2],
        delta_px: [f64; 2],
    ) {
        let (c, mpp) = self.centre_and_scale(scene, layout, slider_in_world_m);
        self.mode = Mode::Free {
            centre_in_world_m: [c[0] - delta_px[0] * mpp, c[1] + delta_px[1] * mpp],
            metres_per_px: mpp,
        };
    }

    /// Follow on (at the current zoom, or closer than the whole table) or off (staying
    /// where the picture is).
    pub fn toggle_follow(
        &mut self,
        scene: &SceneStatic,
        layout: &Layout,
        slider_in_world_m: [f64; 2],
    ) {
        let (c, mpp) = self.centre_and_scale(scene, layout, slider_in_world_m);
        self.mode = match self.mode {
            Mode::Follow { .. } => Mode::Free {
                centre_in_world_m: c,
                metres_per_px: mpp,
            },
            Mode::Fit => Mode::Follow {
                metres_per_px: (0.4 * mpp).max(ZOOM_RANGE_M_PER_PX.0),
            },
            Mode::Free { .. } => Mode::Follow { metres_per_px: mpp },
        };
    }

    /// The camera is in [`Mode::Follow`].
    pub fn following(&self) -> bool {
        matches!(self.mode, Mode::Follow { .. })
    }
}

/// The world point (m) at pixel `p_px` of `view` (the inverse of [`View::world_to_px`]).
pub fn px_to_world(view: &View, p_px: [f64; 2]) -> [f64; 2] {
    let m = view.metres_per_px;
    [
        view.centre_in_world_m[0] + (p_px[0] - 0.5 * f64::from(view.width_px)) * m,
        view.centre_in_world_m[1] - (p_px[1] - 0.5 * f64::from(view.height_px)) * m,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene() -> SceneStatic {
        SceneStatic {
            table_size_m: [4.0, 4.0],
            footprint_m: [0.4, 0.4],
            thrusters: Vec::new(),
            payloads: Vec::new(),
            desired_path_m: Vec::new(),
            rho_ss_m: 0.07,
            controller_name: String::new(),
            scenario_name: String::new(),
            thrust_max_n: 0.7,
            contact: Default::default(),
        }
    }

    fn near(a: [f64; 2], b: [f64; 2], tol: f64) -> bool {
        (a[0] - b[0]).abs() < tol && (a[1] - b[1]).abs() < tol
    }

    #[test]
    fn fit_keeps_the_table_above_the_bar_and_right_of_the_panel_at_any_size() {
        for (w, h, sf) in [
            (1280, 720, 1.0),
            (800, 800, 1.0),
            (2560, 1440, 2.0),
            (500, 900, 1.0),
        ] {
            let l = Layout::new(w, h, sf);
            let v = fit_view(&scene(), &l);
            let tl = v.world_to_px([-2.0, 2.0]);
            let br = v.world_to_px([2.0, -2.0]);
            let bar_top = f64::from(h) - l.bar_height_px();
            assert!(br[1] <= bar_top - l.margin_px() + 1e-6, "{w}x{h}: {br:?}");
            assert!(tl[1] >= l.margin_px() - 1e-6, "{w}x{h}: {tl:?}");
            assert!(br[0] <= f64::from(w) + 1e-6 && tl[0] >= -1e-6);
            // Square table stays square (aspect kept).
            assert!(((br[0] - tl[0]) - (br[1] - tl[1])).abs() < 1e-6);
        }
        // High-DPI: twice the pixels, twice the text, about the same picture scaled (the
        // bar grows with the text only, to stay below the renderer's legend).
        let a = fit_view(&scene(), &Layout::new(1280, 720, 1.0));
        let b = fit_view(&scene(), &Layout::new(2560, 1440, 2.0));
        assert!((a.metres_per_px / b.metres_per_px - 2.0).abs() < 0.1);
        assert_eq!(Layout::new(1, 1, 2.0).text_scale(), 4);
    }

    #[test]
    fn zoom_keeps_the_point_under_the_cursor() {
        let l = Layout::new(1280, 720, 1.0);
        let mut c = ViewCamera::default();
        let cursor = [900.0, 300.0];
        let before = px_to_world(&c.view(&scene(), &l, [0.0; 2]), cursor);
        c.zoom(&scene(), &l, [0.0; 2], 3.0, cursor);
        let v = c.view(&scene(), &l, [0.0; 2]);
        assert!(near(px_to_world(&v, cursor), before, 1e-9));
        assert!(near(v.world_to_px(before), cursor, 1e-6));
        assert!(v.metres_per_px < fit_view(&scene(), &l).metres_per_px);
        for _ in 0..100 {
            c.zoom(&scene(), &l, [0.0; 2], 5.0, cursor);
        }
        assert_eq!(
            c.view(&scene(), &l, [0.0; 2]).metres_per_px,
            ZOOM_RANGE_M_PER_PX.0
        );
    }

    #[test]
    fn pan_moves_the_content_with_the_mouse_and_follow_centres_the_slider() {
        let l = Layout::new(1280, 720, 1.0);
        let mut c = ViewCamera::default();
        let p = [0.5, 0.5];
        let a = c.view(&scene(), &l, [0.0; 2]).world_to_px(p);
        c.pan(&scene(), &l, [0.0; 2], [30.0, -20.0]);
        let b = c.view(&scene(), &l, [0.0; 2]).world_to_px(p);
        assert!(near(b, [a[0] + 30.0, a[1] - 20.0], 1e-6));
        c.toggle_follow(&scene(), &l, [1.0, -1.0]);
        assert!(c.following());
        let v = c.view(&scene(), &l, [1.0, -1.0]);
        let s = v.world_to_px([1.0, -1.0]);
        assert!(
            near(s, [640.0, 0.5 * (720.0 - l.bar_height_px())], 1e-6),
            "{s:?}"
        );
        c.toggle_follow(&scene(), &l, [1.0, -1.0]);
        assert!(!c.following());
        assert!(near(
            c.view(&scene(), &l, [1.0, -1.0]).world_to_px([1.0, -1.0]),
            s,
            1e-6
        ));
    }
}
