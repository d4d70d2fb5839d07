//! The renderer's input: plain data, no GPU, no physics.
//!
//! A run is drawn from one [`SceneStatic`] (what does not change during a run: table,
//! footprint, thrusters, payloads, the whole desired path, the steady-state bound) and
//! one [`FrameDesc`] per drawn frame (pose, desired pose, trail, bound, thrusts, HUD),
//! with [`RenderOptions`] saying how to draw (size, MSAA, layers, camera, colours).
//!
//! Conventions (the same as the rest of slider-twin): world frame X east, Y north,
//! origin at the centre of the table; body frame X_B forward, Y_B left; lengths in metres,
//! angles in radians, counter-clockwise positive; forces in newtons. Colours are
//! `[r, g, b, a]` bytes in sRGB with straight (not premultiplied) alpha.
//!
//! Every number is checked by [`SceneStatic::validate`] and [`FrameDesc::validate`]
//! before anything is drawn, so no NaN or infinity reaches a frame: a bad value is an
//! [`InputError`] naming the field (for example `frame.trail[17].pos_in_world_m[1]`).

use thiserror::Error;

/// A colour: `[r, g, b, a]`, sRGB bytes, straight alpha.
pub type Rgba8 = [u8; 4];

/// Colours of the load phases, the same as the paper's Fig. 11: blue unloaded, green
/// payload 1, red payload 2; further phases reuse purple, orange and brown.
pub const PHASE_COLOURS: [Rgba8; 6] = [
    [31, 90, 200, 255],
    [30, 150, 60, 255],
    [210, 40, 40, 255],
    [130, 70, 180, 255],
    [230, 130, 20, 255],
    [140, 90, 50, 255],
];

/// Colour of load phase `phase` (0 unloaded, 1 payload 1, ...), cycling past the table.
pub fn phase_colour(phase: u8) -> Rgba8 {
    PHASE_COLOURS[usize::from(phase) % PHASE_COLOURS.len()]
}

/// One thruster: where it sits and which way it pushes the Slider.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrusterGeom {
    /// Nozzle position in the body frame (m).
    pub pos_in_body_m: [f64; 2],
    /// Unit direction of the force the thruster puts on the Slider, body frame. The plume
    /// is drawn the opposite way (the exhaust direction). Normalised by the renderer;
    /// must not be zero.
    pub force_dir_in_body: [f64; 2],
}

/// Shape of a payload as seen from above.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PayloadShape {
    /// A rectangular box of `[length along its X, width along its Y]` (m).
    Box {
        /// `[length along its X, width along its Y]` (m).
        size_m: [f64; 2],
    },
    /// A disk of the given radius (m).
    Disk {
        /// Radius (m).
        radius_m: f64,
    },
}

/// One payload that may be mounted on the Slider.
#[derive(Debug, Clone, PartialEq)]
pub struct PayloadGeom {
    /// Shown in the legend, e.g. "payload 1 (0.7 kg box)".
    pub name: String,
    /// Its outline.
    pub shape: PayloadShape,
    /// Centre of the shape in the body frame (m).
    pub pos_in_body_m: [f64; 2],
    /// Rotation of the shape relative to the body frame (rad, CCW).
    pub angle_in_body_rad: f64,
    /// Index into [`PHASE_COLOURS`]; use the load phase the payload starts (1, 2, ...)
    /// so the payload and its part of the trail share a colour.
    pub colour_index: u8,
}

/// What stays the same for a whole run.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneStatic {
    /// Table size `[along X, along Y]` (m); the table is centred at the world origin.
    pub table_size_m: [f64; 2],
    /// Slider footprint `[along X_B, along Y_B]` (m), centred at the body origin.
    pub footprint_m: [f64; 2],
    /// The thrusters, in the platform's order (T1 first).
    pub thrusters: Vec<ThrusterGeom>,
    /// Payloads that may be attached; [`FrameDesc::attached_payloads`] indexes this.
    pub payloads: Vec<PayloadGeom>,
    /// The whole desired path as a polyline of world points (m); may be empty.
    pub desired_path_m: Vec<[f64; 2]>,
    /// Steady-state position bound `rho_ss` (m), drawn dotted around the desired position;
    /// 0 hides it.
    pub rho_ss_m: f64,
    /// Shown in the HUD, e.g. "BLF".
    pub controller_name: String,
    /// Shown in the HUD, e.g. "tracking with payloads".
    pub scenario_name: String,
    /// Thrust of a fully open thruster (N); plume length and opacity are
    /// `thrust / thrust_max_n`.
    pub thrust_max_n: f64,
    /// The table's walls, free payloads and docking interface (default: none of them).
    pub contact: ContactScene,
}

/// The Slider's docking interface as drawn: a point on the body and the way it faces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DockingGeom {
    /// The interface's point, body frame (m).
    pub point_in_body_m: [f64; 2],
    /// The direction it faces, body frame; normalised by the renderer, must not be zero.
    pub direction_in_body: [f64; 2],
}

/// What a run with contacts adds to the scene.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ContactScene {
    /// The table's edges are walls (`[table] edges = "walls"`): drawn as a dark band just
    /// outside [`SceneStatic::table_size_m`].
    pub walls: bool,
    /// Payloads resting on the table as bodies of their own (their `pos_in_body_m` and
    /// `angle_in_body_rad` are unused: [`ContactFrame::free_payloads`] places them).
    pub free_payloads: Vec<PayloadGeom>,
    /// The docking interface, drawn on the Slider.
    pub docking: Option<DockingGeom>,
}

/// Whether a free payload is held, as drawn (its outline).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LatchDraw {
    /// On the table by itself: a thin dark outline.
    Free,
    /// In the latch's joint, not yet locked: a thick amber outline.
    Capturing,
    /// Locked to the Slider: a thick outline in the docking interface's magenta.
    Latched,
}

/// One free payload in one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FreePayloadDraw {
    /// Index into [`ContactScene::free_payloads`].
    pub index: usize,
    /// `[x m, y m, theta rad]` of its centre, world frame.
    pub pose_in_world: [f64; 3],
    /// Its latch state.
    pub latch: LatchDraw,
}

/// What a contact event marker shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MarkerKind {
    /// A capture or the latch locking: green.
    Capture,
    /// A failed capture: red.
    CaptureFailed,
    /// Two bodies touching, or a body hitting a wall: orange.
    Contact,
    /// A release: blue.
    Release,
}

/// A contact event shown for a short time after it happened: a ring that grows and fades.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactMarker {
    /// Where (world, m): the docking point for captures and releases, the point between
    /// the two bodies for contacts, the wall below the body for edge hits.
    pub pos_in_world_m: [f64; 2],
    /// What happened.
    pub kind: MarkerKind,
    /// Its age as a share of the time it is shown, in [0, 1]: 0 just happened.
    pub age: f64,
}

/// What a run with contacts adds to a frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ContactFrame {
    /// The free payloads now.
    pub free_payloads: Vec<FreePayloadDraw>,
    /// The events of the last moments.
    pub markers: Vec<ContactMarker>,
}

/// One point of the actual path, tagged with the load phase it was driven in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrailPoint {
    /// Body origin in the world frame (m).
    pub pos_in_world_m: [f64; 2],
    /// 0 unloaded, 1 payload 1, 2 payload 2, ...; picks the colour (see [`phase_colour`]).
    pub phase: u8,
}

/// What changes from frame to frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameDesc {
    /// Simulation time of the frame (s), shown in the HUD.
    pub t_s: f64,
    /// Slider pose `[x m, y m, theta rad]` in the world frame.
    pub pose_in_world: [f64; 3],
    /// Desired pose `[x m, y m, theta rad]` in the world frame.
    pub desired_pose_in_world: [f64; 3],
    /// The actual path so far, oldest first.
    pub trail: Vec<TrailPoint>,
    /// Current position bound `b(t)` (m): a circle of this radius around the desired
    /// position.
    pub bound_m: f64,
    /// True when the position error is outside `b(t)`: the bound circle turns red.
    pub bound_violated: bool,
    /// Further centres (world, m) of the dotted steady-state bound circle `rho_ss`,
    /// besides the desired position now: an overview puts them along the desired path
    /// (as the paper's Fig. 11 does); empty in a frame of a video.
    pub rho_ss_centres_in_world_m: Vec<[f64; 2]>,
    /// Thrust each thruster delivered this tick (N), in [`SceneStatic::thrusters`] order;
    /// values are clamped to `[0, thrust_max_n]` for drawing.
    pub thrust_n: Vec<f64>,
    /// Indices into [`SceneStatic::payloads`] of the payloads mounted now.
    pub attached_payloads: Vec<usize>,
    /// Extra text lines for the HUD (top-left), below the scenario, controller and time.
    /// ASCII, Latin-1 and Greek letters are drawn; other characters show as `?`.
    pub hud_lines: Vec<String>,
    /// Free payloads and contact markers (default: none).
    pub contact: ContactFrame,
}

/// Which parts of the picture to draw. Table outline, desired path, Slider, thruster
/// nozzles and the scale bar are always drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layers {
    /// The trail of past positions, coloured by load phase.
    pub trail: bool,
    /// The bound circle `b(t)` and the dotted steady-state circle `rho_ss`.
    pub bounds: bool,
    /// A plume behind each thruster that delivers thrust.
    pub plumes: bool,
    /// The table's grid lines.
    pub grid: bool,
    /// The text block top-left and the legend bottom-right.
    pub hud: bool,
}

impl Default for Layers {
    fn default() -> Self {
        Self {
            trail: true,
            bounds: true,
            plumes: true,
            grid: true,
            hud: true,
        }
    }
}

/// Where the camera looks (top-down, north up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Camera {
    /// Fit the whole table with at least `margin_px` pixels around it, centred in the
    /// part of the frame right of a `left_panel_px` wide strip kept for the HUD and the
    /// legend (the strip shrinks when the frame is too narrow to keep it).
    FitTable {
        /// Space kept around the table (px).
        margin_px: f64,
        /// Width of the strip kept at the left for the HUD and legend (px).
        left_panel_px: f64,
    },
    /// Keep the Slider at the centre of the frame, `metres_per_px` metres per pixel.
    Follow {
        /// Metres per pixel.
        metres_per_px: f64,
    },
    /// Look at `centre_in_world_m` with `metres_per_px` metres per pixel.
    Fixed {
        /// World point at the centre of the frame (m).
        centre_in_world_m: [f64; 2],
        /// Metres per pixel.
        metres_per_px: f64,
    },
}

impl Default for Camera {
    fn default() -> Self {
        Camera::FitTable {
            margin_px: 24.0,
            left_panel_px: 400.0,
        }
    }
}

/// Background colours.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Colours {
    /// Outside the table.
    pub background: Rgba8,
    /// The table surface.
    pub table: Rgba8,
}

impl Default for Colours {
    fn default() -> Self {
        Self {
            background: [226, 229, 234, 255],
            table: [252, 252, 250, 255],
        }
    }
}

/// How to draw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderOptions {
    /// Frame width (px) of an off-screen target; a [`crate::Renderer`] drawing
    /// into a view uses that view's own size.
    pub width: u32,
    /// Frame height (px), likewise.
    pub height: u32,
    /// MSAA samples: 1 or 4.
    pub samples: u32,
    /// Which parts to draw.
    pub layers: Layers,
    /// Where the camera looks.
    pub camera: Camera,
    /// Background and table colours.
    pub colours: Colours,
    /// Text scale: a line box of `8 * text_scale` px, an em of `10 * text_scale` px.
    pub text_scale: u32,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self {
            width: 1280,
            height: 720,
            samples: 4,
            layers: Layers::default(),
            camera: Camera::default(),
            colours: Colours::default(),
            text_scale: 2,
        }
    }
}

/// A value in the renderer's input that cannot be drawn.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum InputError {
    /// A number is NaN or infinite.
    #[error("{field} is {value}, not a finite number")]
    NotFinite {
        /// The field, with its path (`frame.trail[17].pos_in_world_m[1]`).
        field: String,
        /// Its value.
        value: f64,
    },
    /// A number that must be positive (a size, a scale) is zero or negative.
    #[error("{field} is {value}, but must be positive")]
    NotPositive {
        /// The field, with its path.
        field: String,
        /// Its value.
        value: f64,
    },
    /// A number that must not be negative (a thrust, a bound) is negative.
    #[error("{field} is {value}, but must not be negative")]
    Negative {
        /// The field, with its path.
        field: String,
        /// Its value.
        value: f64,
    },
    /// `frame.thrust_n` does not have one value per thruster of the scene.
    #[error("{field} has length {got}, but the scene has {expected} thrusters")]
    ThrustCount {
        /// The field.
        field: String,
        /// Its length.
        got: usize,
        /// Thrusters in the scene.
        expected: usize,
    },
    /// An attached payload index is not a payload of the scene.
    #[error("{field} is {index}, but the scene has only {count} payloads")]
    NoSuchPayload {
        /// The field.
        field: String,
        /// The index given.
        index: usize,
        /// Payloads in the scene.
        count: usize,
    },
    /// A thruster's force direction is the zero vector.
    #[error("{field} is the zero vector; a thruster needs a force direction")]
    ZeroDirection {
        /// The field, with its path.
        field: String,
    },
    /// A render option is out of its range (MSAA samples, frame size, text scale).
    #[error("render option {field} is {value}: {why}")]
    BadOption {
        /// The option (`samples`, `width x height`, `text_scale`).
        field: &'static str,
        /// Its value.
        value: String,
        /// What it must be.
        why: &'static str,
    },
}

fn finite(field: impl FnOnce() -> String, value: f64) -> Result<(), InputError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(InputError::NotFinite {
            field: field(),
            value,
        })
    }
}

fn positive(field: impl Fn() -> String, value: f64) -> Result<(), InputError> {
    finite(&field, value)?;
    if value > 0.0 {
        Ok(())
    } else {
        Err(InputError::NotPositive {
            field: field(),
            value,
        })
    }
}

fn non_negative(field: impl Fn() -> String, value: f64) -> Result<(), InputError> {
    finite(&field, value)?;
    if value >= 0.0 {
        Ok(())
    } else {
        Err(InputError::Negative {
            field: field(),
            value,
        })
    }
}

fn finite_all(field: &str, values: &[f64]) -> Result<(), InputError> {
    for (i, v) in values.iter().enumerate() {
        finite(|| format!("{field}[{i}]"), *v)?;
    }
    Ok(())
}

impl SceneStatic {
    /// Checks every number: finite, sizes and `thrust_max_n` positive, `rho_ss_m` not
    /// negative, thruster directions not zero.
    pub fn validate(&self) -> Result<(), InputError> {
        for (i, v) in self.table_size_m.iter().enumerate() {
            positive(|| format!("scene.table_size_m[{i}]"), *v)?;
        }
        for (i, v) in self.footprint_m.iter().enumerate() {
            positive(|| format!("scene.footprint_m[{i}]"), *v)?;
        }
        for (l, t) in self.thrusters.iter().enumerate() {
            finite_all(
                &format!("scene.thrusters[{l}].pos_in_body_m"),
                &t.pos_in_body_m,
            )?;
            let field = format!("scene.thrusters[{l}].force_dir_in_body");
            finite_all(&field, &t.force_dir_in_body)?;
            if t.force_dir_in_body[0].hypot(t.force_dir_in_body[1]) < 1e-9 {
                return Err(InputError::ZeroDirection { field });
            }
        }
        for (k, p) in self.payloads.iter().enumerate() {
            finite_all(
                &format!("scene.payloads[{k}].pos_in_body_m"),
                &p.pos_in_body_m,
            )?;
            finite(
                || format!("scene.payloads[{k}].angle_in_body_rad"),
                p.angle_in_body_rad,
            )?;
            match p.shape {
                PayloadShape::Box { size_m } => {
                    for (i, v) in size_m.iter().enumerate() {
                        positive(|| format!("scene.payloads[{k}].shape.size_m[{i}]"), *v)?;
                    }
                }
                PayloadShape::Disk { radius_m } => {
                    positive(|| format!("scene.payloads[{k}].shape.radius_m"), radius_m)?;
                }
            }
        }
        for (k, p) in self.contact.free_payloads.iter().enumerate() {
            match p.shape {
                PayloadShape::Box { size_m } => {
                    for (i, v) in size_m.iter().enumerate() {
                        positive(
                            || format!("scene.contact.free_payloads[{k}].shape.size_m[{i}]"),
                            *v,
                        )?;
                    }
                }
                PayloadShape::Disk { radius_m } => {
                    positive(
                        || format!("scene.contact.free_payloads[{k}].shape.radius_m"),
                        radius_m,
                    )?;
                }
            }
        }
        if let Some(d) = &self.contact.docking {
            finite_all("scene.contact.docking.point_in_body_m", &d.point_in_body_m)?;
            let field = "scene.contact.docking.direction_in_body".to_string();
            finite_all(&field, &d.direction_in_body)?;
            if d.direction_in_body[0].hypot(d.direction_in_body[1]) < 1e-9 {
                return Err(InputError::ZeroDirection { field });
            }
        }
        for (i, p) in self.desired_path_m.iter().enumerate() {
            finite_all(&format!("scene.desired_path_m[{i}]"), p)?;
        }
        non_negative(|| "scene.rho_ss_m".into(), self.rho_ss_m)?;
        positive(|| "scene.thrust_max_n".into(), self.thrust_max_n)?;
        Ok(())
    }
}

impl FrameDesc {
    /// Checks every number against `scene`: finite, `bound_m` not negative, one thrust
    /// per thruster, payload indices in range. Thrusts may be any finite value (they
    /// are clamped for drawing).
    pub fn validate(&self, scene: &SceneStatic) -> Result<(), InputError> {
        finite(|| "frame.t_s".into(), self.t_s)?;
        finite_all("frame.pose_in_world", &self.pose_in_world)?;
        finite_all("frame.desired_pose_in_world", &self.desired_pose_in_world)?;
        for (i, p) in self.trail.iter().enumerate() {
            finite_all(
                &format!("frame.trail[{i}].pos_in_world_m"),
                &p.pos_in_world_m,
            )?;
        }
        non_negative(|| "frame.bound_m".into(), self.bound_m)?;
        for (i, c) in self.rho_ss_centres_in_world_m.iter().enumerate() {
            finite_all(&format!("frame.rho_ss_centres_in_world_m[{i}]"), c)?;
        }
        if self.thrust_n.len() != scene.thrusters.len() {
            return Err(InputError::ThrustCount {
                field: "frame.thrust_n".into(),
                got: self.thrust_n.len(),
                expected: scene.thrusters.len(),
            });
        }
        finite_all("frame.thrust_n", &self.thrust_n)?;
        for (i, &k) in self.attached_payloads.iter().enumerate() {
            if k >= scene.payloads.len() {
                return Err(InputError::NoSuchPayload {
                    field: format!("frame.attached_payloads[{i}]"),
                    index: k,
                    count: scene.payloads.len(),
                });
            }
        }
        for (i, p) in self.contact.free_payloads.iter().enumerate() {
            if p.index >= scene.contact.free_payloads.len() {
                return Err(InputError::NoSuchPayload {
                    field: format!("frame.contact.free_payloads[{i}].index"),
                    index: p.index,
                    count: scene.contact.free_payloads.len(),
                });
            }
            finite_all(
                &format!("frame.contact.free_payloads[{i}].pose_in_world"),
                &p.pose_in_world,
            )?;
        }
        for (i, m) in self.contact.markers.iter().enumerate() {
            finite_all(
                &format!("frame.contact.markers[{i}].pos_in_world_m"),
                &m.pos_in_world_m,
            )?;
            finite(|| format!("frame.contact.markers[{i}].age"), m.age)?;
        }
        Ok(())
    }
}

impl RenderOptions {
    /// Checks the size, sample count, text scale and camera.
    pub fn validate(&self) -> Result<(), InputError> {
        if self.width == 0 || self.height == 0 {
            return Err(InputError::BadOption {
                field: "width x height",
                value: format!("{}x{}", self.width, self.height),
                why: "both must be at least 1 pixel",
            });
        }
        if self.samples != 1 && self.samples != 4 {
            return Err(InputError::BadOption {
                field: "samples",
                value: self.samples.to_string(),
                why: "MSAA sample count must be 1 or 4",
            });
        }
        if self.text_scale == 0 || self.text_scale > 8 {
            return Err(InputError::BadOption {
                field: "text_scale",
                value: self.text_scale.to_string(),
                why: "must be 1..=8",
            });
        }
        match self.camera {
            Camera::FitTable {
                margin_px,
                left_panel_px,
            } => {
                non_negative(|| "options.camera.margin_px".into(), margin_px)?;
                non_negative(|| "options.camera.left_panel_px".into(), left_panel_px)?;
            }
            Camera::Fixed {
                centre_in_world_m,
                metres_per_px,
            } => {
                finite_all("options.camera.centre_in_world_m", &centre_in_world_m)?;
                positive(|| "options.camera.metres_per_px".into(), metres_per_px)?;
            }
            Camera::Follow { metres_per_px } => {
                positive(|| "options.camera.metres_per_px".into(), metres_per_px)?;
            }
        }
        Ok(())
    }
}

/// The world-to-pixel mapping of one frame: pixel x grows east, pixel y grows south,
/// pixel (0, 0) is the top-left corner of the top-left pixel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    /// Frame width (px).
    pub width_px: u32,
    /// Frame height (px).
    pub height_px: u32,
    /// World point at the centre of the frame (m).
    pub centre_in_world_m: [f64; 2],
    /// Metres per pixel.
    pub metres_per_px: f64,
}

impl View {
    /// The view `camera` gives for a `width_px` x `height_px` frame of `scene` with the
    /// Slider at `slider_pos_in_world_m` (used by [`Camera::Follow`] only).
    pub fn new(
        camera: &Camera,
        scene: &SceneStatic,
        slider_pos_in_world_m: [f64; 2],
        width_px: u32,
        height_px: u32,
    ) -> Self {
        let (centre_in_world_m, metres_per_px) = match *camera {
            Camera::FitTable {
                margin_px,
                left_panel_px,
            } => {
                let (w, h) = (f64::from(width_px), f64::from(height_px));
                let avail_h = (h - 2.0 * margin_px).max(1.0);
                // Keep the panel only as far as the table still gets the full height.
                let table_w_px = avail_h * scene.table_size_m[0] / scene.table_size_m[1];
                let panel = left_panel_px.min(w - 2.0 * margin_px - table_w_px).max(0.0);
                let avail_w = (w - panel - 2.0 * margin_px).max(1.0);
                let mpp = (scene.table_size_m[0] / avail_w).max(scene.table_size_m[1] / avail_h);
                // The table centre sits at the centre of the region right of the panel.
                let shift_px = 0.5 * panel;
                ([-shift_px * mpp, 0.0], mpp)
            }
            Camera::Follow { metres_per_px } => (slider_pos_in_world_m, metres_per_px),
            Camera::Fixed {
                centre_in_world_m,
                metres_per_px,
            } => (centre_in_world_m, metres_per_px),
        };
        Self {
            width_px,
            height_px,
            centre_in_world_m,
            metres_per_px,
        }
    }

    /// Pixels per metre.
    pub fn px_per_m(&self) -> f64 {
        1.0 / self.metres_per_px
    }

    /// Pixel coordinates of a world point (m).
    pub fn world_to_px(&self, p_in_world_m: [f64; 2]) -> [f64; 2] {
        let s = self.px_per_m();
        [
            f64::from(self.width_px) * 0.5 + (p_in_world_m[0] - self.centre_in_world_m[0]) * s,
            f64::from(self.height_px) * 0.5 - (p_in_world_m[1] - self.centre_in_world_m[1]) * s,
        ]
    }
}

/// A body-frame point (m) moved to the world frame by `pose = [x, y, theta]`.
pub fn body_to_world(pose_in_world: [f64; 3], p_in_body_m: [f64; 2]) -> [f64; 2] {
    let (s, c) = pose_in_world[2].sin_cos();
    [
        pose_in_world[0] + c * p_in_body_m[0] - s * p_in_body_m[1],
        pose_in_world[1] + s * p_in_body_m[0] + c * p_in_body_m[1],
    ]
}

/// Screen-space drawing on top of a frame, in pixels (x right, y down, origin top-left):
/// what a window viewer adds around the picture (a timeline bar, a help panel, a status
/// line, a drag arrow). Drawn after everything else in the order rectangles, lines, text
/// (text of the frame's own HUD and legend is drawn with it, on top of all shapes, so
/// keep overlay panels clear of them). The default is empty and draws nothing.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overlay {
    /// Rectangles, drawn first.
    pub rects: Vec<OverlayRect>,
    /// Lines, drawn over the rectangles.
    pub lines: Vec<OverlayLine>,
    /// Text lines, drawn last.
    pub texts: Vec<OverlayText>,
}

/// An axis-aligned filled rectangle, optionally outlined (1 px).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OverlayRect {
    /// Top-left corner (px).
    pub min_px: [f32; 2],
    /// Bottom-right corner (px).
    pub max_px: [f32; 2],
    /// Fill colour.
    pub fill: Rgba8,
    /// Outline colour; `None`: no outline.
    pub edge: Option<Rgba8>,
}

/// A straight line `width_px` wide, with an arrow head at `to_px` when `arrow`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OverlayLine {
    /// Start (px).
    pub from_px: [f32; 2],
    /// End (px), where the arrow head goes.
    pub to_px: [f32; 2],
    /// Width (px), positive.
    pub width_px: f32,
    /// Colour.
    pub colour: Rgba8,
    /// Draw an arrow head at `to_px`.
    pub arrow: bool,
}

/// One line of text with the top-left corner of its line box at `origin_px`, at text
/// scale `scale` (1..=8: a line box of `8 * scale` px, see [`crate::text`]).
#[derive(Debug, Clone, PartialEq)]
pub struct OverlayText {
    /// Top-left corner of the line box (px).
    pub origin_px: [f32; 2],
    /// The text (ASCII, Latin-1 and Greek letters; other characters show as `?`).
    pub text: String,
    /// Text scale, 1 to 8.
    pub scale: u32,
    /// Colour.
    pub colour: Rgba8,
}

impl Overlay {
    /// Nothing to draw.
    pub fn is_empty(&self) -> bool {
        self.rects.is_empty() && self.lines.is_empty() && self.texts.is_empty()
    }

    /// Checks every coordinate is finite, line widths positive and text scales 1..=8.
    pub fn validate(&self) -> Result<(), InputError> {
        let all = |field: &str, v: &[f32]| -> Result<(), InputError> {
            for (i, x) in v.iter().enumerate() {
                finite(|| format!("{field}[{i}]"), f64::from(*x))?;
            }
            Ok(())
        };
        for (k, r) in self.rects.iter().enumerate() {
            all(&format!("overlay.rects[{k}].min_px"), &r.min_px)?;
            all(&format!("overlay.rects[{k}].max_px"), &r.max_px)?;
        }
        for (k, l) in self.lines.iter().enumerate() {
            all(&format!("overlay.lines[{k}].from_px"), &l.from_px)?;
            all(&format!("overlay.lines[{k}].to_px"), &l.to_px)?;
            positive(
                || format!("overlay.lines[{k}].width_px"),
                f64::from(l.width_px),
            )?;
        }
        for (k, t) in self.texts.iter().enumerate() {
            all(&format!("overlay.texts[{k}].origin_px"), &t.origin_px)?;
            if t.scale == 0 || t.scale > 8 {
                return Err(InputError::BadOption {
                    field: "overlay text scale",
                    value: t.scale.to_string(),
                    why: "must be 1..=8",
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene() -> SceneStatic {
        SceneStatic {
            table_size_m: [4.0, 4.0],
            footprint_m: [0.4, 0.4],
            thrusters: vec![ThrusterGeom {
                pos_in_body_m: [0.14, -0.14],
                force_dir_in_body: [-1.0, 0.0],
            }],
            payloads: Vec::new(),
            desired_path_m: Vec::new(),
            rho_ss_m: 0.07,
            controller_name: String::new(),
            scenario_name: String::new(),
            thrust_max_n: 0.7,
            contact: Default::default(),
        }
    }

    #[test]
    fn fit_table_keeps_the_panel_and_fits_the_height() {
        let v = View::new(&Camera::default(), &scene(), [0.0, 0.0], 1280, 720);
        // 720 - 2 * 24 px for 4 m.
        assert!((v.px_per_m() - 672.0 / 4.0).abs() < 1e-9);
        let left = v.world_to_px([-2.0, 2.0]);
        let right = v.world_to_px([2.0, -2.0]);
        assert!((left[1] - 24.0).abs() < 1e-9 && (right[1] - 696.0).abs() < 1e-9);
        // Centred in the 880 px right of the 400 px panel.
        assert!((0.5 * (left[0] + right[0]) - (400.0 + 440.0)).abs() < 1e-9);
        assert!(left[0] >= 400.0);
    }

    #[test]
    fn fit_table_drops_the_panel_on_a_narrow_frame() {
        let v = View::new(&Camera::default(), &scene(), [0.0, 0.0], 600, 800);
        let l = v.world_to_px([-2.0, 0.0]);
        let r = v.world_to_px([2.0, 0.0]);
        assert!(l[0] >= 24.0 - 1e-9 && r[0] <= 576.0 + 1e-9, "{l:?} {r:?}");
    }

    #[test]
    fn world_to_px_flips_y_and_follow_centres_the_slider() {
        let cam = Camera::Follow {
            metres_per_px: 0.01,
        };
        let v = View::new(&cam, &scene(), [1.0, -0.5], 200, 100);
        let near =
            |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9;
        assert!(near(v.world_to_px([1.0, -0.5]), [100.0, 50.0]));
        assert!(near(v.world_to_px([1.1, -0.4]), [110.0, 40.0]));
    }

    #[test]
    fn body_to_world_rotates_ccw() {
        let p = body_to_world([1.0, 2.0, std::f64::consts::FRAC_PI_2], [0.1, 0.0]);
        assert!((p[0] - 1.0).abs() < 1e-12 && (p[1] - 2.1).abs() < 1e-12);
    }

    #[test]
    fn validation_names_the_field() {
        let mut s = scene();
        s.thrusters[0].force_dir_in_body = [0.0, 0.0];
        let e = s.validate().unwrap_err().to_string();
        assert!(e.contains("scene.thrusters[0].force_dir_in_body"), "{e}");
        let s = SceneStatic {
            thrust_max_n: 0.0,
            ..scene()
        };
        assert!(
            s.validate()
                .unwrap_err()
                .to_string()
                .contains("scene.thrust_max_n")
        );
        let f = FrameDesc {
            t_s: 0.0,
            pose_in_world: [0.0; 3],
            desired_pose_in_world: [0.0, f64::NAN, 0.0],
            trail: Vec::new(),
            bound_m: 0.1,
            bound_violated: false,
            rho_ss_centres_in_world_m: Vec::new(),
            thrust_n: vec![0.0],
            attached_payloads: Vec::new(),
            hud_lines: Vec::new(),
            contact: Default::default(),
        };
        let e = f.validate(&scene()).unwrap_err().to_string();
        assert!(e.contains("frame.desired_pose_in_world[1]"), "{e}");
        let f = FrameDesc {
            desired_pose_in_world: [0.0; 3],
            thrust_n: vec![0.0, 0.0],
            attached_payloads: vec![3],
            ..f
        };
        assert!(matches!(
            f.validate(&scene()),
            Err(InputError::ThrustCount { got: 2, .. })
        ));
        let f = FrameDesc {
            thrust_n: vec![0.0],
            ..f
        };
        assert!(matches!(
            f.validate(&scene()),
            Err(InputError::NoSuchPayload { index: 3, .. })
        ));
        let o = RenderOptions {
            samples: 2,
            ..RenderOptions::default()
        };
        assert!(o.validate().unwrap_err().to_string().contains("samples"));
    }
}
