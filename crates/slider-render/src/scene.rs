//! Lays one frame out as triangles: what is drawn where, in which colour, in which order.
//!
//! Input: a validated [`SceneStatic`], [`FrameDesc`] and [`RenderOptions`], and the
//! [`View`] of the target. Output: a [`Mesh`] in pixel coordinates, painted back to
//! front over a target cleared to the table colour: background around the table, grid,
//! table edge, desired path, the tint inside `b(t)`, trail, plumes, Slider (translucent),
//! payloads, nozzles, heading mark, then the circle of `b(t)`, the dotted steady-state
//! bound and the desired pose marker on top (so they show when the error is small and
//! the bound lies inside the footprint), HUD, legend, scale bar. Line widths and marker
//! sizes are in pixels; geometry of the platform is in metres through the view. No GPU
//! here, so it is tested on its own.
//!
//! The frame is laid out in three parts, [`build_under`] (what depends only on the scene,
//! options and view and lies under everything), [`build_dynamic`] (what changes) and
//! [`build_over`] (legend and scale bar), so that a sequence of frames can draw the first
//! and last once (`super::layered`). Panels and text lie on whole pixels, so they look the
//! same with and without multisampling.

use super::frame::{
    FrameDesc, LatchDraw, MarkerKind, Overlay, PayloadShape, RenderOptions, Rgba8, SceneStatic,
    View, body_to_world, phase_colour,
};
use super::mesh::{Mesh, P, circle_points};
use super::text::{GLYPH_PX, draw_text, text_size_px};

/// Colours of the drawing itself (the backgrounds are in [`RenderOptions::colours`]).
mod ink {
    use super::Rgba8;
    pub const GRID_MINOR: Rgba8 = [233, 235, 239, 255];
    pub const GRID_MAJOR: Rgba8 = [212, 216, 223, 255];
    pub const TABLE_EDGE: Rgba8 = [88, 94, 108, 255];
    pub const DESIRED: Rgba8 = [28, 28, 28, 255];
    pub const RHO_SS: Rgba8 = [70, 70, 78, 255];
    pub const BOUND_OK: Rgba8 = [18, 140, 122, 255];
    pub const BOUND_OK_FILL: Rgba8 = [18, 140, 122, 22];
    pub const BOUND_BAD: Rgba8 = [222, 24, 24, 255];
    pub const BOUND_BAD_FILL: Rgba8 = [222, 24, 24, 48];
    pub const BODY: Rgba8 = [170, 179, 196, 215];
    pub const BODY_EDGE: Rgba8 = [46, 52, 66, 255];
    pub const NOZZLE: Rgba8 = [58, 60, 70, 255];
    pub const PLUME: [u8; 3] = [255, 128, 16];
    pub const HEADING: Rgba8 = [30, 34, 46, 255];
    pub const TEXT: Rgba8 = [24, 27, 36, 255];
    pub const HALO: Rgba8 = [255, 255, 255, 120];
    pub const PANEL: Rgba8 = [250, 251, 253, 255];
    pub const PANEL_EDGE: Rgba8 = [150, 156, 168, 255];
    /// The table's walls.
    pub const WALL: Rgba8 = [60, 64, 76, 255];
    /// The docking interface, and the outline of a latched payload.
    pub const DOCK: Rgba8 = [200, 20, 160, 255];
    /// The outline of a payload in the latch's joint, not yet locked.
    pub const CAPTURING: Rgba8 = [245, 160, 0, 255];
    /// The outline of a free payload.
    pub const FREE_EDGE: Rgba8 = [40, 44, 56, 255];
    /// Contact event markers.
    pub const MARK_CAPTURE: [u8; 3] = [20, 170, 60];
    pub const MARK_FAILED: [u8; 3] = [225, 30, 30];
    pub const MARK_CONTACT: [u8; 3] = [240, 120, 0];
    pub const MARK_RELEASE: [u8; 3] = [30, 100, 230];
}

/// Sizes in pixels.
mod px {
    pub const GRID: f32 = 1.0;
    pub const TABLE_EDGE: f32 = 2.0;
    pub const DESIRED: f32 = 1.5;
    pub const TRAIL: f32 = 2.5;
    pub const BOUND: f32 = 2.0;
    pub const BOUND_BAD: f32 = 3.0;
    pub const RHO_SS: f32 = 1.6;
    pub const BODY_EDGE: f32 = 2.0;
    pub const MARKER_R: f32 = 5.0;
    pub const MARKER_TICK: f32 = 26.0;
    /// Trail points closer than this to the last kept one are skipped.
    pub const TRAIL_MIN_STEP: f64 = 0.75;
    /// Width of a wall band outside the table's edge.
    pub const WALL: f32 = 6.0;
    /// Outline of a free payload, and of a held one.
    pub const FREE_EDGE: f32 = 1.5;
    pub const HELD_EDGE: f32 = 3.5;
    /// The docking interface: its bar across the direction, and its tick along it.
    pub const DOCK_BAR: f32 = 4.0;
    pub const DOCK_TICK: f32 = 12.0;
    /// A contact marker's ring: radius when new and when it fades out, and its width.
    pub const MARK_R0: f32 = 6.0;
    pub const MARK_R1: f32 = 22.0;
    pub const MARK_W: f32 = 3.0;
}

/// Sizes on the platform in metres.
mod m {
    /// Nozzle length along the exhaust and width across it.
    pub const NOZZLE_LEN: f64 = 0.035;
    pub const NOZZLE_W: f64 = 0.02;
    /// Plume length at full thrust, and half-widths at its root and tip.
    pub const PLUME_LEN: f64 = 0.30;
    pub const PLUME_ROOT_HW: f64 = 0.011;
    pub const PLUME_TIP_HW: f64 = 0.05;
    /// Opacity of the plume root at full thrust.
    pub const PLUME_ALPHA: f64 = 0.92;
    /// Share of the full plume (length, tip width, opacity) drawn for the smallest thrust:
    /// at thrust fraction `u > 0` the plume is `PLUME_MIN + (1 - PLUME_MIN) u` of the full
    /// one, so a valve open for a short part of the tick still shows.
    pub const PLUME_MIN: f64 = 0.3;
    /// Grid spacing.
    pub const GRID: f64 = 0.5;
}

fn f(p: [f64; 2]) -> P {
    [p[0] as f32, p[1] as f32]
}

fn with_alpha(c: Rgba8, a: u8) -> Rgba8 {
    [c[0], c[1], c[2], a]
}

/// `c` moved towards white by `t` (0..1).
fn lighten(c: Rgba8, t: f32) -> Rgba8 {
    let l = |x: u8| (f32::from(x) + (255.0 - f32::from(x)) * t).round() as u8;
    [l(c[0]), l(c[1]), l(c[2]), c[3]]
}

/// `c` moved towards black by `t` (0..1).
fn darken(c: Rgba8, t: f32) -> Rgba8 {
    let d = |x: u8| (f32::from(x) * (1.0 - t)).round() as u8;
    [d(c[0]), d(c[1]), d(c[2]), c[3]]
}

/// The colour the target is cleared to before [`build_frame`]'s triangles: the table
/// colour, so the (usually larger) table costs no fill; the background around it is drawn.
pub fn clear_colour(opts: &RenderOptions) -> Rgba8 {
    opts.colours.table
}

/// Lays out the whole frame into `mesh` (which is cleared first), to be drawn over a
/// target cleared to [`clear_colour`]. Inputs must be validated. The frame is the three
/// parts in this order: [`build_under`], [`build_dynamic`], [`build_over`] (text is
/// drawn after all shapes, see [`Mesh::text`]).
pub fn build_frame(
    mesh: &mut Mesh,
    scene: &SceneStatic,
    frame: &FrameDesc,
    opts: &RenderOptions,
    view: &View,
) {
    mesh.clear();
    build_under(mesh, scene, opts, view);
    build_dynamic(mesh, scene, frame, opts, view);
    build_over(mesh, scene, opts, view);
}

/// Appends what lies under everything and depends only on the scene, the options and
/// the view (not on the frame): the background around the table, the grid, the table
/// edge and the whole desired path. A sequence of frames with one view can draw it once
/// (`super::layered`).
pub fn build_under(mesh: &mut Mesh, scene: &SceneStatic, opts: &RenderOptions, view: &View) {
    let w2p = |p: [f64; 2]| f(view.world_to_px(p));

    // Table.
    let [tw, th] = [scene.table_size_m[0] * 0.5, scene.table_size_m[1] * 0.5];
    let corners = [[-tw, -th], [tw, -th], [tw, th], [-tw, th]].map(w2p);
    background(mesh, view, corners, opts.colours.background);
    if opts.layers.grid {
        grid(mesh, view, tw, th);
    }
    mesh.polyline(&corners, px::TABLE_EDGE, true, |_| ink::TABLE_EDGE);
    if scene.contact.walls {
        // A band just outside each edge, its inner side on the edge.
        let w = px::WALL;
        let [x0, y0] = [
            corners[0][0].min(corners[2][0]),
            corners[0][1].min(corners[2][1]),
        ];
        let [x1, y1] = [
            corners[0][0].max(corners[2][0]),
            corners[0][1].max(corners[2][1]),
        ];
        mesh.rect([x0 - w, y0 - w], [x1 + w, y0], ink::WALL);
        mesh.rect([x0 - w, y1], [x1 + w, y1 + w], ink::WALL);
        mesh.rect([x0 - w, y0], [x0, y1], ink::WALL);
        mesh.rect([x1, y0], [x1 + w, y1], ink::WALL);
    }

    // Desired path, whole.
    if scene.desired_path_m.len() >= 2 {
        let pts: Vec<P> = scene.desired_path_m.iter().map(|&p| w2p(p)).collect();
        let first = scene.desired_path_m[0];
        let last = scene.desired_path_m[scene.desired_path_m.len() - 1];
        let closed = (first[0] - last[0]).hypot(first[1] - last[1]) < 1e-9;
        mesh.polyline(&pts, px::DESIRED, closed, |_| ink::DESIRED);
    }
}

/// Appends what changes from frame to frame, over [`build_under`]: [`build_moving`],
/// then [`build_hud`] (with the HUD layer).
pub fn build_dynamic(
    mesh: &mut Mesh,
    scene: &SceneStatic,
    frame: &FrameDesc,
    opts: &RenderOptions,
    view: &View,
) {
    build_moving(mesh, scene, frame, opts, view);
    if opts.layers.hud {
        build_hud(mesh, scene, frame, opts);
    }
}

/// Appends the changing drawing on the table: the tint inside `b(t)`, the trail, the
/// Slider with its plumes and payloads, the bound circles and the desired pose marker.
pub fn build_moving(
    mesh: &mut Mesh,
    scene: &SceneStatic,
    frame: &FrameDesc,
    opts: &RenderOptions,
    view: &View,
) {
    let w2p = |p: [f64; 2]| f(view.world_to_px(p));
    let s = view.px_per_m();
    let layers = opts.layers;

    // The tint inside the bound goes under the trail and the Slider; its circle goes on
    // top further down.
    let desired_px = w2p([
        frame.desired_pose_in_world[0],
        frame.desired_pose_in_world[1],
    ]);
    let bound_px = (frame.bound_m * s) as f32;
    if layers.bounds && bound_px > 0.5 {
        let fill = if frame.bound_violated {
            ink::BOUND_BAD_FILL
        } else {
            ink::BOUND_OK_FILL
        };
        mesh.disk(desired_px, bound_px, fill);
    }

    if layers.trail {
        trail(mesh, frame, view);
    }

    slider(mesh, scene, frame, opts, view);
    free_payloads(mesh, scene, frame, view);
    contact_markers(mesh, frame, view);

    // Bounds and the desired pose go over the Slider so they stay visible when the
    // error is small (the bound is then smaller than the footprint).
    if layers.bounds {
        if bound_px > 0.5 {
            let (edge, width) = if frame.bound_violated {
                (ink::BOUND_BAD, px::BOUND_BAD)
            } else {
                (ink::BOUND_OK, px::BOUND)
            };
            // A pale halo keeps the circle legible over the Slider and its payloads.
            mesh.circle(desired_px, bound_px, width + 2.0, ink::HALO);
            mesh.circle(desired_px, bound_px, width, edge);
        }
        if scene.rho_ss_m > 0.0 {
            let r = (scene.rho_ss_m * s) as f32;
            let centres = std::iter::once(desired_px)
                .chain(frame.rho_ss_centres_in_world_m.iter().map(|&c| w2p(c)));
            for c in centres {
                mesh.dotted_circle(c, r, px::RHO_SS, 3.0, 3.5, ink::RHO_SS);
            }
        }
    }
    desired_marker(mesh, desired_px, frame.desired_pose_in_world[2]);
}

/// Appends what lies over everything and depends only on the scene, the options and the
/// view: the legend (with the HUD layer) and the scale bar.
pub fn build_over(mesh: &mut Mesh, scene: &SceneStatic, opts: &RenderOptions, view: &View) {
    if opts.layers.hud {
        legend(mesh, scene, opts, view);
    }
    scale_bar(mesh, opts, view);
}

/// Fills the frame outside the table rectangle (its corners in pixels) with `colour`.
fn background(mesh: &mut Mesh, view: &View, corners: [P; 4], colour: Rgba8) {
    let (w, h) = (view.width_px as f32, view.height_px as f32);
    let min = |k: usize| corners.iter().map(|c| c[k]).fold(f32::INFINITY, f32::min);
    let max = |k: usize| {
        corners
            .iter()
            .map(|c| c[k])
            .fold(f32::NEG_INFINITY, f32::max)
    };
    let (x0, x1) = (min(0).clamp(0.0, w), max(0).clamp(0.0, w));
    let (y0, y1) = (min(1).clamp(0.0, h), max(1).clamp(0.0, h));
    let mut rect = |min: P, max: P| {
        if max[0] > min[0] && max[1] > min[1] {
            mesh.rect(min, max, colour);
        }
    };
    rect([0.0, 0.0], [w, y0]);
    rect([0.0, y1], [w, h]);
    rect([0.0, y0], [x0, y1]);
    rect([x1, y0], [w, y1]);
}

/// A ring at the desired position with a tick along the desired heading.
fn desired_marker(mesh: &mut Mesh, c: P, theta_rad: f64) {
    let (sd, cd) = theta_rad.sin_cos();
    let dir = [cd as f32, -sd as f32];
    let at = |r: f32| [c[0] + r * dir[0], c[1] + r * dir[1]];
    mesh.circle(c, px::MARKER_R, 2.0, ink::DESIRED);
    mesh.line(at(px::MARKER_R), at(px::MARKER_TICK), 2.0, ink::DESIRED);
}

fn grid(mesh: &mut Mesh, view: &View, tw: f64, th: f64) {
    let w2p = |p: [f64; 2]| f(view.world_to_px(p));
    let lines = |half: f64| {
        let n = (half / m::GRID).floor() as i64;
        (-n..=n).map(|k| k as f64 * m::GRID)
    };
    // Minor lines first so the major (whole-metre) lines cross over them.
    for major in [false, true] {
        let colour = if major {
            ink::GRID_MAJOR
        } else {
            ink::GRID_MINOR
        };
        let is_major = |v: f64| (v - v.round()).abs() < 1e-9;
        for x in lines(tw).filter(|&x| is_major(x) == major && x.abs() < tw - 1e-9) {
            mesh.line(w2p([x, -th]), w2p([x, th]), px::GRID, colour);
        }
        for y in lines(th).filter(|&y| is_major(y) == major && y.abs() < th - 1e-9) {
            mesh.line(w2p([-tw, y]), w2p([tw, y]), px::GRID, colour);
        }
    }
}

fn trail(mesh: &mut Mesh, frame: &FrameDesc, view: &View) {
    // Decimate in pixel space, but keep every phase change and the newest point.
    let mut pts: Vec<P> = Vec::with_capacity(frame.trail.len());
    let mut phases: Vec<u8> = Vec::with_capacity(frame.trail.len());
    let mut last: Option<([f64; 2], u8)> = None;
    for (i, tp) in frame.trail.iter().enumerate() {
        let p = view.world_to_px(tp.pos_in_world_m);
        let keep = match last {
            None => true,
            Some((q, ph)) => {
                ph != tp.phase
                    || i + 1 == frame.trail.len()
                    || (p[0] - q[0]).hypot(p[1] - q[1]) >= px::TRAIL_MIN_STEP
            }
        };
        if keep {
            pts.push(f(p));
            phases.push(tp.phase);
            last = Some((p, tp.phase));
        }
    }
    // The segment into a point takes that point's phase.
    mesh.polyline(&pts, px::TRAIL, false, |i| {
        phase_colour(phases[(i + 1).min(phases.len() - 1)])
    });
}

fn slider(
    mesh: &mut Mesh,
    scene: &SceneStatic,
    frame: &FrameDesc,
    opts: &RenderOptions,
    view: &View,
) {
    let pose = frame.pose_in_world;
    let b2p = |p: [f64; 2]| f(view.world_to_px(body_to_world(pose, p)));

    // Plumes under the body, so they come out from under its edge.
    if opts.layers.plumes {
        for (t, &thrust) in scene.thrusters.iter().zip(&frame.thrust_n) {
            let u = (thrust / scene.thrust_max_n).clamp(0.0, 1.0);
            if u <= 0.0 {
                continue;
            }
            let u = m::PLUME_MIN + (1.0 - m::PLUME_MIN) * u;
            let (e, n) = exhaust_axes(t.force_dir_in_body);
            let root = add(t.pos_in_body_m, mul(e, m::NOZZLE_LEN));
            let tip = add(root, mul(e, m::PLUME_LEN * u));
            let tip_hw = m::PLUME_ROOT_HW + (m::PLUME_TIP_HW - m::PLUME_ROOT_HW) * u;
            let r0 = b2p(add(root, mul(n, m::PLUME_ROOT_HW)));
            let r1 = b2p(add(root, mul(n, -m::PLUME_ROOT_HW)));
            let t0 = b2p(add(tip, mul(n, tip_hw)));
            let t1 = b2p(add(tip, mul(n, -tip_hw)));
            let a = (255.0 * m::PLUME_ALPHA * u).round() as u8;
            let root_c = [ink::PLUME[0], ink::PLUME[1], ink::PLUME[2], a];
            let tip_c = [
                ink::PLUME[0],
                ink::PLUME[1].saturating_add(60),
                ink::PLUME[2],
                0,
            ];
            mesh.tri3(r0, r1, t1, [root_c, root_c, tip_c]);
            mesh.tri3(r0, t1, t0, [root_c, tip_c, tip_c]);
        }
    }

    // Footprint.
    let [hx, hy] = [scene.footprint_m[0] * 0.5, scene.footprint_m[1] * 0.5];
    let body = [[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]].map(b2p);
    mesh.convex(&body, ink::BODY);

    // Attached payloads at their mounted place.
    let mut attached: Vec<usize> = frame.attached_payloads.clone();
    attached.sort_unstable();
    attached.dedup();
    for k in attached {
        let p = &scene.payloads[k];
        let colour = phase_colour(p.colour_index);
        let (fill, edge) = (lighten(colour, 0.3), darken(colour, 0.25));
        let (sa, ca) = p.angle_in_body_rad.sin_cos();
        let in_body = |q: [f64; 2]| {
            [
                p.pos_in_body_m[0] + ca * q[0] - sa * q[1],
                p.pos_in_body_m[1] + sa * q[0] + ca * q[1],
            ]
        };
        let outline: Vec<P> = match p.shape {
            PayloadShape::Box { size_m } => {
                let [a, b] = [size_m[0] * 0.5, size_m[1] * 0.5];
                [[-a, -b], [a, -b], [a, b], [-a, b]]
                    .iter()
                    .map(|&q| b2p(in_body(q)))
                    .collect()
            }
            PayloadShape::Disk { radius_m } => {
                let c = b2p(p.pos_in_body_m);
                circle_points(
                    c,
                    (radius_m * view.px_per_m()) as f32,
                    0.0,
                    std::f32::consts::TAU,
                )
            }
        };
        mesh.convex(&outline, fill);
        mesh.polyline(&outline, 2.0, true, |_| edge);
    }
    mesh.polyline(&body, px::BODY_EDGE, true, |_| ink::BODY_EDGE);

    // The docking interface: a bar across its direction at its point, and a tick along it.
    if let Some(d) = &scene.contact.docking {
        let l = d.direction_in_body[0].hypot(d.direction_in_body[1]);
        let u = [d.direction_in_body[0] / l, d.direction_in_body[1] / l];
        let n = [-u[1], u[0]];
        let s = view.px_per_m().max(1e-9);
        let half_bar = 0.5 * f64::from(px::DOCK_TICK) / s;
        let tick = f64::from(px::DOCK_TICK) / s;
        let pt = d.point_in_body_m;
        mesh.line(
            b2p(add(pt, mul(n, half_bar))),
            b2p(add(pt, mul(n, -half_bar))),
            px::DOCK_BAR,
            ink::DOCK,
        );
        mesh.line(b2p(pt), b2p(add(pt, mul(u, tick))), 2.0, ink::DOCK);
    }

    // Nozzles: short dark blocks pointing the way the gas leaves.
    for t in &scene.thrusters {
        let (e, n) = exhaust_axes(t.force_dir_in_body);
        let a = t.pos_in_body_m;
        let b = add(a, mul(e, m::NOZZLE_LEN));
        let hw = 0.5 * m::NOZZLE_W;
        let q = [
            add(a, mul(n, hw * 0.7)),
            add(b, mul(n, hw)),
            add(b, mul(n, -hw)),
            add(a, mul(n, -hw * 0.7)),
        ]
        .map(b2p);
        mesh.convex(&q, ink::NOZZLE);
    }

    // Heading mark: an arrow along X_B from the body origin.
    let tip_m = 0.75 * hx;
    let head_m = 0.22 * hx;
    let shaft_end = b2p([tip_m - head_m, 0.0]);
    mesh.line(b2p([0.0, 0.0]), shaft_end, 3.0, ink::HEADING);
    mesh.convex(
        &[
            b2p([tip_m, 0.0]),
            b2p([tip_m - head_m, 0.55 * head_m]),
            b2p([tip_m - head_m, -0.55 * head_m]),
        ],
        ink::HEADING,
    );
    mesh.disk(b2p([0.0, 0.0]), 3.5, ink::HEADING);
}

/// The outline of a payload shape centred at `c_in_world_m` and turned by `theta_rad`, in
/// pixels.
fn shape_outline(shape: PayloadShape, pose_in_world: [f64; 3], view: &View) -> Vec<P> {
    let w2p = |p: [f64; 2]| f(view.world_to_px(body_to_world(pose_in_world, p)));
    match shape {
        PayloadShape::Box { size_m } => {
            let [a, b] = [size_m[0] * 0.5, size_m[1] * 0.5];
            [[-a, -b], [a, -b], [a, b], [-a, b]].map(w2p).to_vec()
        }
        PayloadShape::Disk { radius_m } => circle_points(
            w2p([0.0, 0.0]),
            (radius_m * view.px_per_m()) as f32,
            0.0,
            std::f32::consts::TAU,
        ),
    }
}

/// The free payloads at their poses, in their colour; the outline tells the latch state.
fn free_payloads(mesh: &mut Mesh, scene: &SceneStatic, frame: &FrameDesc, view: &View) {
    for d in &frame.contact.free_payloads {
        let p = &scene.contact.free_payloads[d.index];
        let outline = shape_outline(p.shape, d.pose_in_world, view);
        mesh.convex(&outline, phase_colour(p.colour_index));
        let (width, edge) = match d.latch {
            LatchDraw::Free => (px::FREE_EDGE, ink::FREE_EDGE),
            LatchDraw::Capturing => (px::HELD_EDGE, ink::CAPTURING),
            LatchDraw::Latched => (px::HELD_EDGE, ink::DOCK),
        };
        mesh.polyline(&outline, width, true, |_| edge);
    }
}

/// A ring per recent contact event, growing and fading with its age.
fn contact_markers(mesh: &mut Mesh, frame: &FrameDesc, view: &View) {
    for m in &frame.contact.markers {
        let age = m.age.clamp(0.0, 1.0) as f32;
        let rgb = match m.kind {
            MarkerKind::Capture => ink::MARK_CAPTURE,
            MarkerKind::CaptureFailed => ink::MARK_FAILED,
            MarkerKind::Contact => ink::MARK_CONTACT,
            MarkerKind::Release => ink::MARK_RELEASE,
        };
        let a = (255.0 * (1.0 - 0.7 * age)).round() as u8;
        let r = px::MARK_R0 + (px::MARK_R1 - px::MARK_R0) * age;
        let c = f(view.world_to_px(m.pos_in_world_m));
        mesh.circle(c, r, px::MARK_W + 2.0, ink::HALO);
        mesh.circle(c, r, px::MARK_W, [rgb[0], rgb[1], rgb[2], a]);
    }
}

/// Unit exhaust direction (opposite to the force) and its left normal, body frame.
fn exhaust_axes(force_dir: [f64; 2]) -> ([f64; 2], [f64; 2]) {
    let l = force_dir[0].hypot(force_dir[1]);
    let e = [-force_dir[0] / l, -force_dir[1] / l];
    (e, [-e[1], e[0]])
}

fn add(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] + b[0], a[1] + b[1]]
}
fn mul(a: [f64; 2], k: f64) -> [f64; 2] {
    [a[0] * k, a[1] * k]
}

/// Appends a validated [`Overlay`] to `mesh` (after [`build_frame`]): rectangles, then
/// lines (with arrow heads), then text.
pub fn build_overlay(mesh: &mut Mesh, overlay: &Overlay) {
    for r in &overlay.rects {
        mesh.rect(r.min_px, r.max_px, r.fill);
        if let Some(edge) = r.edge {
            let (a, b) = (r.min_px, r.max_px);
            mesh.polyline(&[a, [b[0], a[1]], b, [a[0], b[1]]], 1.0, true, |_| edge);
        }
    }
    for l in &overlay.lines {
        let d = [l.to_px[0] - l.from_px[0], l.to_px[1] - l.from_px[1]];
        let len = d[0].hypot(d[1]);
        if len < 1e-3 {
            continue;
        }
        let u = [d[0] / len, d[1] / len];
        let head = if l.arrow {
            (4.0 * l.width_px).max(10.0).min(0.5 * len)
        } else {
            0.0
        };
        let shaft_end = [l.to_px[0] - u[0] * head, l.to_px[1] - u[1] * head];
        mesh.line(l.from_px, shaft_end, l.width_px, l.colour);
        if head > 0.0 {
            let n = [-u[1] * 0.5 * head, u[0] * 0.5 * head];
            mesh.tri(
                l.to_px,
                [shaft_end[0] + n[0], shaft_end[1] + n[1]],
                [shaft_end[0] - n[0], shaft_end[1] - n[1]],
                l.colour,
            );
        }
    }
    for t in &overlay.texts {
        draw_text(mesh, t.origin_px, &t.text, t.scale, t.colour);
    }
}

/// Pixel margin of the HUD, legend and scale bar from the frame edges.
const EDGE_PX: f32 = 16.0;

/// The text lines of the HUD block for this frame.
pub fn hud_text(scene: &SceneStatic, frame: &FrameDesc) -> Vec<String> {
    let mut lines = Vec::with_capacity(3 + frame.hud_lines.len());
    if !scene.scenario_name.is_empty() {
        lines.push(scene.scenario_name.clone());
    }
    if !scene.controller_name.is_empty() {
        lines.push(format!("controller: {}", scene.controller_name));
    }
    lines.push(format!("t = {:.2} s", frame.t_s));
    lines.extend(frame.hud_lines.iter().cloned());
    lines
}

/// Appends the HUD block (top-left): a panel and text on whole pixels only, so it is the
/// same picture with or without multisampling.
pub fn build_hud(mesh: &mut Mesh, scene: &SceneStatic, frame: &FrameDesc, opts: &RenderOptions) {
    let lines = hud_text(scene, frame);
    let sc = opts.text_scale;
    let line_h = (GLYPH_PX * sc) as f32 * 1.45;
    let pad = 10.0;
    let text_w = lines
        .iter()
        .map(|l| text_size_px(l, sc)[0])
        .max()
        .unwrap_or(0) as f32;
    let text_h = line_h * lines.len() as f32 - (line_h - (GLYPH_PX * sc) as f32);
    let min = [EDGE_PX, EDGE_PX];
    let max = [EDGE_PX + text_w + 2.0 * pad, EDGE_PX + text_h + 2.0 * pad];
    panel(mesh, min, max);
    for (i, l) in lines.iter().enumerate() {
        draw_text(
            mesh,
            [min[0] + pad, min[1] + pad + i as f32 * line_h],
            l,
            sc,
            ink::TEXT,
        );
    }
}

/// A panel on whole pixels: the fill, and a 1 px edge on its outermost pixels (so it
/// looks the same with and without multisampling).
fn panel(mesh: &mut Mesh, min: P, max: P) {
    let (min, max) = (
        [min[0].round(), min[1].round()],
        [max[0].round(), max[1].round()],
    );
    mesh.rect(min, max, ink::PANEL);
    let (a, b) = ([min[0] + 0.5, min[1] + 0.5], [max[0] - 0.5, max[1] - 0.5]);
    mesh.polyline(&[a, [b[0], a[1]], b, [a[0], b[1]]], 1.0, true, |_| {
        ink::PANEL_EDGE
    });
}

/// What a legend row shows as its swatch.
enum Swatch {
    Line(Rgba8, f32),
    Dotted(Rgba8),
    Circle(Rgba8),
    Patch(Rgba8),
}

fn legend(mesh: &mut Mesh, scene: &SceneStatic, opts: &RenderOptions, view: &View) {
    let mut rows: Vec<(Swatch, String)> = vec![
        (
            Swatch::Line(ink::DESIRED, px::DESIRED),
            "desired path".into(),
        ),
        (Swatch::Line(phase_colour(0), px::TRAIL), "unloaded".into()),
    ];
    for p in scene.payloads.iter().chain(&scene.contact.free_payloads) {
        rows.push((
            Swatch::Line(phase_colour(p.colour_index), px::TRAIL),
            p.name.clone(),
        ));
    }
    if scene.contact.docking.is_some() {
        rows.push((
            Swatch::Line(ink::DOCK, px::DOCK_BAR),
            "docking / latched".into(),
        ));
        rows.push((
            Swatch::Line(ink::CAPTURING, px::HELD_EDGE),
            "capturing".into(),
        ));
    }
    if opts.layers.bounds {
        rows.push((Swatch::Circle(ink::BOUND_OK), "bound b(t)".into()));
        rows.push((Swatch::Circle(ink::BOUND_BAD), "error outside b(t)".into()));
        if scene.rho_ss_m > 0.0 {
            rows.push((Swatch::Dotted(ink::RHO_SS), "steady-state bound".into()));
        }
    }
    if opts.layers.plumes {
        rows.push((
            Swatch::Patch([ink::PLUME[0], ink::PLUME[1], ink::PLUME[2], 235]),
            "thruster open".into(),
        ));
    }
    let sc = opts.text_scale;
    let glyph = (GLYPH_PX * sc) as f32;
    let line_h = glyph * 1.6;
    let pad = 10.0;
    let swatch_w = 3.0 * glyph;
    let text_w = rows
        .iter()
        .map(|(_, t)| text_size_px(t, sc)[0])
        .max()
        .unwrap_or(0) as f32;
    let w = pad * 2.0 + swatch_w + glyph * 0.75 + text_w;
    let h = pad * 2.0 + line_h * rows.len() as f32 - (line_h - glyph);
    // Above the scale bar, bottom-left.
    let bottom = view.height_px as f32 - EDGE_PX - scale_bar_height(sc) - 12.0;
    let min = [EDGE_PX, bottom - h];
    panel(mesh, min, [min[0] + w, bottom]);
    for (i, (sw, text)) in rows.iter().enumerate() {
        let y = min[1] + pad + i as f32 * line_h;
        let (x0, x1, ym) = (min[0] + pad, min[0] + pad + swatch_w, y + 0.5 * glyph);
        match *sw {
            Swatch::Line(c, width) => mesh.line([x0, ym], [x1, ym], width, c),
            Swatch::Dotted(c) => {
                let mut x = x0;
                while x + 3.0 <= x1 {
                    mesh.line([x, ym], [x + 3.0, ym], px::RHO_SS, c);
                    x += 6.5;
                }
            }
            Swatch::Circle(c) => mesh.circle([0.5 * (x0 + x1), ym], 0.45 * glyph, px::BOUND, c),
            Swatch::Patch(c) => mesh.tri3(
                [x0, ym],
                [x1, ym - 0.4 * glyph],
                [x1, ym + 0.4 * glyph],
                [c, with_alpha(c, 0), with_alpha(c, 0)],
            ),
        }
        draw_text(mesh, [x1 + glyph * 0.75, y], text, sc, ink::TEXT);
    }
}

fn scale_bar_height(text_scale: u32) -> f32 {
    (GLYPH_PX * text_scale) as f32 + 14.0
}

/// The scale bar's length (m): the longest of 1-2-5 steps that fits in about 180 px.
pub fn scale_bar_length_m(view: &View) -> f64 {
    let max_m = 180.0 * view.metres_per_px;
    let mut best = 0.01;
    for exp in -2..=3 {
        for k in [1.0, 2.0, 5.0] {
            let l = k * 10f64.powi(exp);
            if l <= max_m {
                best = l;
            }
        }
    }
    best
}

fn scale_bar(mesh: &mut Mesh, opts: &RenderOptions, view: &View) {
    let sc = opts.text_scale;
    let len_m = scale_bar_length_m(view);
    let len_px = (len_m * view.px_per_m()) as f32;
    let x0 = EDGE_PX + 4.0;
    let y = view.height_px as f32 - EDGE_PX - 4.0;
    let x1 = x0 + len_px;
    let decimals = (-len_m.log10().floor()).max(0.0) as usize;
    let label = format!("{len_m:.decimals$} m");
    let [tw, th] = text_size_px(&label, sc);
    let text_y = y - 8.0 - th as f32;
    let min = [EDGE_PX - 6.0, text_y - 6.0];
    let max = [x1.max(x0 + tw as f32) + 10.0, y + 6.0];
    mesh.rect(min, max, ink::PANEL);
    // Bar with end ticks, in alternating halves like a map scale.
    mesh.rect([x0, y - 4.0], [x1, y], ink::TEXT);
    mesh.rect(
        [x0 + 0.25 * len_px, y - 3.0],
        [x0 + 0.5 * len_px, y - 1.0],
        [255, 255, 255, 255],
    );
    mesh.rect(
        [x0 + 0.75 * len_px, y - 3.0],
        [x1, y - 1.0],
        [255, 255, 255, 255],
    );
    mesh.rect([x0, y - 9.0], [x0 + 2.0, y], ink::TEXT);
    mesh.rect([x1 - 2.0, y - 9.0], [x1, y], ink::TEXT);
    draw_text(
        mesh,
        [0.5 * (x0 + x1) - 0.5 * tw as f32, text_y],
        &label,
        sc,
        ink::TEXT,
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::{Camera, PayloadGeom, ThrusterGeom, TrailPoint};

    fn scene() -> SceneStatic {
        SceneStatic {
            table_size_m: [4.0, 3.0],
            footprint_m: [0.4, 0.4],
            thrusters: vec![ThrusterGeom {
                pos_in_body_m: [0.14, -0.14],
                force_dir_in_body: [-1.0, 0.0],
            }],
            payloads: vec![PayloadGeom {
                name: "disk".into(),
                shape: PayloadShape::Disk { radius_m: 0.1 },
                pos_in_body_m: [0.0, 0.0],
                angle_in_body_rad: 0.0,
                colour_index: 2,
            }],
            desired_path_m: vec![[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [1.0, 0.0]],
            rho_ss_m: 0.07,
            controller_name: "BLF".into(),
            scenario_name: "test".into(),
            thrust_max_n: 0.7,
            contact: Default::default(),
        }
    }

    #[test]
    fn odd_but_valid_input_gives_finite_vertices() {
        let scene = scene();
        let frame = FrameDesc {
            t_s: 1e9,
            pose_in_world: [1e6, -1e6, 1e5],
            desired_pose_in_world: [0.0, 0.0, -7.0],
            trail: vec![
                TrailPoint {
                    pos_in_world_m: [0.0, 0.0],
                    phase: 0,
                };
                5
            ],
            bound_m: 1e4,
            bound_violated: true,
            rho_ss_centres_in_world_m: vec![[0.5, 0.5], [1e6, 0.0]],
            thrust_n: vec![-3.0],
            attached_payloads: vec![0, 0],
            hud_lines: vec!["\u{1F600} unknown glyph".into()],
            contact: Default::default(),
        };
        for camera in [
            Camera::default(),
            Camera::Follow {
                metres_per_px: 1e-4,
            },
        ] {
            let opts = RenderOptions {
                camera,
                ..RenderOptions::default()
            };
            let view = View::new(&opts.camera, &scene, [1e6, -1e6], 1280, 720);
            let mut mesh = Mesh::default();
            build_frame(&mut mesh, &scene, &frame, &opts, &view);
            assert!(!mesh.vertices.is_empty() && !mesh.text.is_empty());
            assert_eq!(mesh.vertices.len() % 3, 0);
            assert!(
                mesh.vertices
                    .iter()
                    .all(|v| v.pos_px.iter().all(|c| c.is_finite()))
            );
            assert!(
                mesh.text
                    .iter()
                    .all(|v| v.pos_px.iter().all(|c| c.is_finite()))
            );
        }
    }

    #[test]
    fn scale_bar_is_a_1_2_5_length_that_fits() {
        let s = scene();
        for mpp in [0.0005, 0.002, 0.006, 0.03] {
            let v = View::new(
                &Camera::Fixed {
                    centre_in_world_m: [0.0, 0.0],
                    metres_per_px: mpp,
                },
                &s,
                [0.0, 0.0],
                640,
                480,
            );
            let l = scale_bar_length_m(&v);
            let px = l / mpp;
            assert!(
                (60.0..=180.0).contains(&px),
                "{l} m at {mpp} m/px is {px} px"
            );
            let mantissa = l / 10f64.powf(l.log10().floor());
            assert!(
                [1.0, 2.0, 5.0].iter().any(|m| (mantissa - m).abs() < 1e-9),
                "{l}"
            );
        }
    }

    #[test]
    fn hud_starts_with_scenario_controller_and_time() {
        let frame = FrameDesc {
            t_s: 12.345,
            pose_in_world: [0.0; 3],
            desired_pose_in_world: [0.0; 3],
            trail: Vec::new(),
            bound_m: 0.1,
            bound_violated: false,
            rho_ss_centres_in_world_m: Vec::new(),
            thrust_n: vec![0.0],
            attached_payloads: Vec::new(),
            hud_lines: vec!["extra".into()],
            contact: Default::default(),
        };
        let lines = hud_text(&scene(), &frame);
        assert_eq!(lines, ["test", "controller: BLF", "t = 12.35 s", "extra"]);
    }
}
