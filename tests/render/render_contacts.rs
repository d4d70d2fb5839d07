//! Pixel facts and a golden of a scene with contacts, on the pinned software
//! adapter (GL, llvmpipe) with 4x MSAA: the walls lie just outside the table's edges at
//! its size times the scale; a free payload's colour is at its pose and not elsewhere; the
//! latch state is the outline's colour; the docking interface is on the Slider's face;
//! a capture's marker is a ring of the drawn radius at its place. Every expected pixel
//! place is computed here from the scene's numbers and the view's scale.

use crate::render_common;

use render_common::{check_goldens, offscreen, scene};
use slider_twin::render::{
    Camera, ContactFrame, ContactMarker, ContactScene, DockingGeom, FrameDesc, FreePayloadDraw,
    LatchDraw, Layers, MarkerKind, PayloadGeom, PayloadShape, RenderOptions, SceneStatic, View,
    phase_colour,
};

const W: u32 = 640;
const H: u32 = 480;
const MPP: f64 = 0.004;
/// A 2 m x 1.6 m table: its edges at x = +-1 m (320 -+ 250 px), y = +-0.8 m (240 -+ 200 px).
const TABLE_M: [f64; 2] = [2.0, 1.6];
const TABLE: [u8; 3] = [252, 252, 250];
const WALL: [u8; 3] = [60, 64, 76];
const DOCK: [u8; 3] = [200, 20, 160];
const CAPTURING: [u8; 3] = [245, 160, 0];

fn options() -> RenderOptions {
    RenderOptions {
        width: W,
        height: H,
        samples: 4,
        layers: Layers {
            grid: false,
            hud: false,
            trail: false,
            bounds: false,
            plumes: false,
        },
        camera: Camera::Fixed {
            centre_in_world_m: [0.0, 0.0],
            metres_per_px: MPP,
        },
        ..RenderOptions::default()
    }
}

/// The free payloads: a 0.12 m box (colour 3) and a 0.1 m disk (colour 4).
fn contact_scene() -> SceneStatic {
    let geom = |name: &str, shape, colour_index| PayloadGeom {
        name: name.into(),
        shape,
        pos_in_body_m: [0.0; 2],
        angle_in_body_rad: 0.0,
        colour_index,
    };
    SceneStatic {
        table_size_m: TABLE_M,
        desired_path_m: Vec::new(),
        rho_ss_m: 0.0,
        payloads: Vec::new(),
        contact: ContactScene {
            walls: true,
            free_payloads: vec![
                geom(
                    "box (free)",
                    PayloadShape::Box {
                        size_m: [0.12, 0.12],
                    },
                    3,
                ),
                geom("disk (free)", PayloadShape::Disk { radius_m: 0.1 }, 4),
            ],
            docking: Some(DockingGeom {
                point_in_body_m: [0.2, 0.0],
                direction_in_body: [1.0, 0.0],
            }),
        },
        ..scene()
    }
}

/// The Slider at (-0.5, 0) heading +X; the box at `box_pose` in `latch`; the disk free at
/// (0.6, -0.4); a capture marker `age` old at the docking point (-0.3, 0).
fn contact_frame(box_pose: [f64; 3], latch: LatchDraw, age: f64) -> FrameDesc {
    FrameDesc {
        t_s: 24.3,
        pose_in_world: [-0.5, 0.0, 0.0],
        desired_pose_in_world: [-0.5, 0.0, 0.0],
        trail: Vec::new(),
        bound_m: 0.0,
        bound_violated: false,
        rho_ss_centres_in_world_m: Vec::new(),
        thrust_n: vec![0.0; 8],
        attached_payloads: Vec::new(),
        hud_lines: Vec::new(),
        contact: ContactFrame {
            free_payloads: vec![
                FreePayloadDraw {
                    index: 0,
                    pose_in_world: box_pose,
                    latch,
                },
                FreePayloadDraw {
                    index: 1,
                    pose_in_world: [0.6, -0.4, 0.0],
                    latch: LatchDraw::Free,
                },
            ],
            markers: vec![ContactMarker {
                pos_in_world_m: [-0.3, 0.0],
                kind: MarkerKind::Capture,
                age,
            }],
        },
    }
}

fn pixel(img: &image::RgbaImage, xy: [f64; 2]) -> [u8; 3] {
    let p = img.get_pixel(xy[0].floor() as u32, xy[1].floor() as u32);
    [p[0], p[1], p[2]]
}

fn near(a: [u8; 3], b: [u8; 3], tol: u8) -> bool {
    a.iter().zip(b).all(|(x, y)| x.abs_diff(y) <= tol)
}

fn view(scene: &SceneStatic, f: &FrameDesc) -> View {
    View::new(
        &options().camera,
        scene,
        [f.pose_in_world[0], f.pose_in_world[1]],
        W,
        H,
    )
}

#[test]
fn walls_lie_just_outside_the_table_edges_at_its_size_times_the_scale() {
    let s = contact_scene();
    let f = contact_frame([0.5, 0.4, 0.0], LatchDraw::Free, 2.0);
    let img = offscreen(options()).render_image(&s, &f).unwrap();
    let v = view(&s, &f);
    assert!((v.px_per_m() - 1.0 / MPP).abs() < 1e-9);
    // Edges at 320 +- 1 m / 0.004 m/px = 70 and 570 px, 240 -+ 200 = 40 and 440 px; the
    // 6 px wall band outside each, the table inside (clear of the 2 px edge line).
    for (inside, wall) in [
        ([566.0, 300.0], [573.0, 300.0]),
        ([74.0, 300.0], [67.0, 300.0]),
        ([200.0, 44.0], [200.0, 37.0]),
        ([200.0, 436.0], [200.0, 443.0]),
    ] {
        assert!(
            near(pixel(&img, inside), TABLE, 2),
            "{inside:?}: {:?}",
            pixel(&img, inside)
        );
        assert!(
            near(pixel(&img, wall), WALL, 2),
            "{wall:?}: {:?}",
            pixel(&img, wall)
        );
    }
    // Beyond the band (7 px and more outside) the background again.
    assert!(!near(pixel(&img, [578.0, 300.0]), WALL, 10));
    // Without walls, no band.
    let open = SceneStatic {
        contact: ContactScene {
            walls: false,
            ..s.contact.clone()
        },
        ..s.clone()
    };
    let img = offscreen(options()).render_image(&open, &f).unwrap();
    assert!(!near(pixel(&img, [573.0, 300.0]), WALL, 10));
}

#[test]
fn a_free_payload_is_drawn_in_its_colour_at_its_pose_and_not_elsewhere() {
    let s = contact_scene();
    let green_box = phase_colour(3);
    let colour = [green_box[0], green_box[1], green_box[2]];
    for pose in [[0.5, 0.4, 0.0], [-0.2, -0.5, 0.7]] {
        let f = contact_frame(pose, LatchDraw::Free, 2.0);
        let img = offscreen(options()).render_image(&s, &f).unwrap();
        let v = view(&s, &f);
        let at = v.world_to_px([pose[0], pose[1]]);
        assert!(
            near(pixel(&img, at), colour, 2),
            "{pose:?}: {:?}",
            pixel(&img, at)
        );
        // 4 cm from the centre along its own X: inside (half side 6 cm).
        let (s4, c4) = (0.04 * pose[2].sin(), 0.04 * pose[2].cos());
        let inside = v.world_to_px([pose[0] + c4, pose[1] + s4]);
        assert!(near(pixel(&img, inside), colour, 2));
        // 9 cm away (beyond the corner's 8.5 cm): the table.
        let outside = v.world_to_px([
            pose[0] + 0.09 * (pose[2] + 0.3).cos(),
            pose[1] + 0.09 * (pose[2] + 0.3).sin(),
        ]);
        assert!(
            near(pixel(&img, outside), TABLE, 2),
            "{:?}",
            pixel(&img, outside)
        );
        // The other pose of the two has no box colour.
        let other = if pose[0] > 0.0 {
            [-0.2, -0.5]
        } else {
            [0.5, 0.4]
        };
        assert!(!near(pixel(&img, v.world_to_px(other)), colour, 30));
    }
    // The disk in its own colour at its place.
    let f = contact_frame([0.5, 0.4, 0.0], LatchDraw::Free, 2.0);
    let img = offscreen(options()).render_image(&s, &f).unwrap();
    let v = view(&s, &f);
    let c = phase_colour(4);
    assert!(near(
        pixel(&img, v.world_to_px([0.6, -0.4])),
        [c[0], c[1], c[2]],
        2
    ));
}

#[test]
fn the_latch_state_is_the_outline_colour_and_the_docking_interface_is_on_the_face() {
    let s = contact_scene();
    // Docked against the face: the box's centre 0.2 + 0.06 m ahead of the Slider's.
    let pose = [-0.24, 0.0, 0.0];
    // The box's right edge at x = -0.18 m; its 3.5 px outline is centred on it.
    let edge = |img: &image::RgbaImage, v: &View| pixel(img, v.world_to_px([-0.18, 0.03]));
    let outline = |latch| {
        let f = contact_frame(pose, latch, 2.0);
        let img = offscreen(options()).render_image(&s, &f).unwrap();
        let v = view(&s, &f);
        (edge(&img, &v), img, v)
    };
    let (latched, _, v) = outline(LatchDraw::Latched);
    assert!(near(latched, DOCK, 12), "{latched:?}");
    let (capturing, _, _) = outline(LatchDraw::Capturing);
    assert!(near(capturing, CAPTURING, 12), "{capturing:?}");
    let (free, _, _) = outline(LatchDraw::Free);
    assert!(
        !near(free, DOCK, 40) && !near(free, CAPTURING, 40),
        "{free:?}"
    );
    // The docking bar: 12 px across the direction at the point (-0.3, 0) m, 4 px wide;
    // 4 px above the point (1.6 cm) is on it, beyond the box (drawn over it here).
    let f = contact_frame([0.5, 0.4, 0.0], LatchDraw::Free, 2.0);
    let img2 = offscreen(options()).render_image(&s, &f).unwrap();
    let bar = v.world_to_px([-0.3, 4.0 * MPP]);
    assert!(near(pixel(&img2, bar), DOCK, 12), "{:?}", pixel(&img2, bar));
}

#[test]
fn a_capture_marker_is_a_green_ring_that_grows_with_its_age() {
    let s = contact_scene();
    let at = [-0.3, 0.0];
    for (age, r_px) in [(0.0, 6.0), (0.5, 14.0)] {
        let f = contact_frame([0.5, 0.4, 0.0], LatchDraw::Free, age);
        let img = offscreen(options()).render_image(&s, &f).unwrap();
        let v = view(&s, &f);
        let c = v.world_to_px(at);
        // Straight down (the Slider's body is there too, but the ring is drawn over it).
        let on = pixel(&img, [c[0], c[1] + r_px]);
        let alpha = 1.0 - 0.7 * age;
        assert!(
            on[1] > on[0] + 40 && on[1] > on[2] + 40,
            "age {age}: {on:?} (alpha {alpha})"
        );
    }
}

#[test]
fn golden_contact_scene() {
    let s = SceneStatic {
        table_size_m: [3.0, 3.0],
        ..contact_scene()
    };
    let f = FrameDesc {
        hud_lines: vec!["load      box".into()],
        ..contact_frame([-0.24, 0.0, 0.0], LatchDraw::Capturing, 0.3)
    };
    let opts = RenderOptions {
        width: 1280,
        height: 720,
        samples: 4,
        ..RenderOptions::default()
    };
    let img = offscreen(opts).render_image(&s, &f).unwrap();
    check_goldens(&[("render_contact_scene", &img)]);
}
