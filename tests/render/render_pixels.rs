//! Pixel facts of rendered frames, checked on a pinned software adapter (GL, llvmpipe)
//! with 4x MSAA: open thrusters have plume pixels in their exhaust direction and closed
//! ones none; the bound circle's radius in pixels is `b(t)` times the scale; a payload
//! shows when attached and not before; bad numbers are refused naming the field; the
//! same input gives the same bytes.

use crate::render_common;

use std::f64::consts::{FRAC_PI_2, PI};

use render_common::{LAYOUT, THRUST_MAX_N, offscreen, scene};
use slider_twin::render::wgpu;
use slider_twin::render::{
    Camera, FrameDesc, GpuError, GpuRequest, Layers, OffscreenError, OffscreenTarget, RenderError,
    RenderOptions, Renderer, SceneStatic, View, body_to_world,
};

const W: u32 = 640;
const H: u32 = 480;
const MPP: f64 = 0.004;
/// The table colour of the default [`slider_twin::render::Colours`].
const TABLE: [u8; 3] = [252, 252, 250];

fn options() -> RenderOptions {
    RenderOptions {
        width: W,
        height: H,
        samples: 4,
        layers: Layers {
            grid: false,
            hud: false,
            ..Layers::default()
        },
        camera: Camera::Fixed {
            centre_in_world_m: [0.0, 0.0],
            metres_per_px: MPP,
        },
        ..RenderOptions::default()
    }
}

/// The hand-made scene without the desired path and the steady-state circle, so rays
/// and probes meet nothing else.
fn bare_scene() -> SceneStatic {
    SceneStatic {
        desired_path_m: Vec::new(),
        rho_ss_m: 0.0,
        ..scene()
    }
}

fn frame(pose: [f64; 3], desired: [f64; 3], thrust_n: [f64; 8]) -> FrameDesc {
    FrameDesc {
        t_s: 1.0,
        pose_in_world: pose,
        desired_pose_in_world: desired,
        trail: Vec::new(),
        bound_m: 0.0,
        bound_violated: false,
        rho_ss_centres_in_world_m: Vec::new(),
        thrust_n: thrust_n.to_vec(),
        attached_payloads: Vec::new(),
        hud_lines: Vec::new(),
        contact: Default::default(),
    }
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

fn render(scene: &SceneStatic, f: &FrameDesc) -> image::RgbaImage {
    offscreen(options()).render_image(scene, f).unwrap()
}

fn pixel_at(img: &image::RgbaImage, v: &View, p_in_world_m: [f64; 2]) -> [u8; 3] {
    let [x, y] = v.world_to_px(p_in_world_m);
    let p = img.get_pixel(x.floor() as u32, y.floor() as u32);
    [p[0], p[1], p[2]]
}

/// A point on the exhaust axis of thruster `l`, `d_m` from its nozzle (body frame).
fn exhaust_probe(pose: [f64; 3], l: usize, d_m: f64) -> [f64; 2] {
    let (force, pos) = LAYOUT[l];
    body_to_world(pose, [pos[0] - force[0] * d_m, pos[1] - force[1] * d_m])
}

fn is_plume(c: [u8; 3]) -> bool {
    c[0] > 200 && c[2] < 200 && c[0] as i32 - c[2] as i32 > 60
}

fn is_table(c: [u8; 3]) -> bool {
    c.iter().zip(TABLE).all(|(a, b)| a.abs_diff(b) <= 2)
}

/// 0.11 m from the nozzle is 0.05 m outside the footprint for every thruster.
const PROBE_M: f64 = 0.11;

#[test]
fn open_thruster_has_a_plume_in_its_exhaust_direction_and_closed_ones_none() {
    let scene = bare_scene();
    let pose = [0.1, -0.05, 0.3];
    for open in 0..8 {
        let mut thrust = [0.0; 8];
        thrust[open] = THRUST_MAX_N;
        let f = frame(pose, [-1.0, 0.8, 0.0], thrust);
        let img = render(&scene, &f);
        let v = view(&scene, &f);
        for (l, &(force, pos)) in LAYOUT.iter().enumerate() {
            let c = pixel_at(&img, &v, exhaust_probe(pose, l, PROBE_M));
            if l == open {
                assert!(
                    is_plume(c),
                    "T{} open: probe colour {c:?} is no plume",
                    l + 1
                );
                // Nothing on the opposite side (the force side) of the nozzle.
                let behind =
                    body_to_world(pose, [pos[0] + force[0] * 0.2, pos[1] + force[1] * 0.2]);
                let b = pixel_at(&img, &v, behind);
                assert!(
                    !is_plume(b),
                    "T{}: plume colour {b:?} on the force side",
                    l + 1
                );
            } else {
                assert!(
                    is_table(c),
                    "T{} closed (T{} open): probe colour {c:?}",
                    l + 1,
                    open + 1
                );
            }
        }
    }
    let img = render(&scene, &frame(pose, [-1.0, 0.8, 0.0], [0.0; 8]));
    let v = view(&scene, &frame(pose, [-1.0, 0.8, 0.0], [0.0; 8]));
    for l in 0..8 {
        let c = pixel_at(&img, &v, exhaust_probe(pose, l, PROBE_M));
        assert!(is_table(c), "all closed: T{} probe colour {c:?}", l + 1);
    }
}

#[test]
fn plume_length_follows_thrust() {
    let scene = bare_scene();
    let pose = [0.0, 0.0, 0.0];
    let probe = exhaust_probe(pose, 0, 0.25);
    let mut full = [0.0; 8];
    full[0] = THRUST_MAX_N;
    let mut half = [0.0; 8];
    half[0] = 0.5 * THRUST_MAX_N;
    let f_full = frame(pose, [-1.0, 0.8, 0.0], full);
    let f_half = frame(pose, [-1.0, 0.8, 0.0], half);
    let v = view(&scene, &f_full);
    let c_full = pixel_at(&render(&scene, &f_full), &v, probe);
    let c_half = pixel_at(&render(&scene, &f_half), &v, probe);
    assert!(c_full[2] < 235, "full thrust reaches 0.25 m: {c_full:?}");
    assert!(
        is_table(c_half),
        "half thrust (0.15 m plume) does not: {c_half:?}"
    );
    // Nearer the nozzle, half thrust is fainter than full thrust.
    let near = exhaust_probe(pose, 0, PROBE_M);
    let n_full = pixel_at(&render(&scene, &f_full), &v, near);
    let n_half = pixel_at(&render(&scene, &f_half), &v, near);
    assert!(
        is_plume(n_half) || n_half[2] < 240,
        "half thrust visible near: {n_half:?}"
    );
    assert!(
        n_half[2] > n_full[2],
        "half {n_half:?} fainter than full {n_full:?}"
    );
}

/// Radius of the circle drawn around `c_px`, found along a ray: the centroid of the
/// circle's ink (how much darker than the table the green channel is) between
/// 40 px from the centre and the frame edge.
fn radius_along_ray(img: &image::RgbaImage, c_px: [f64; 2], angle_rad: f64) -> (f64, [u8; 3]) {
    let (s, c) = angle_rad.sin_cos();
    let (mut sum_w, mut sum_wd) = (0.0, 0.0);
    let mut darkest = ([0u8; 3], 0.0);
    let mut d = 40.0;
    while d < 300.0 {
        let (x, y) = (c_px[0] + d * c, c_px[1] - d * s);
        if x < 0.0 || y < 0.0 || x >= W as f64 || y >= H as f64 {
            break;
        }
        let p = img.get_pixel(x as u32, y as u32);
        let ink = (TABLE[1] as f64 - p[1] as f64).max(0.0);
        if ink > 80.0 {
            sum_w += ink;
            sum_wd += ink * d;
            if ink > darkest.1 {
                darkest = ([p[0], p[1], p[2]], ink);
            }
        }
        d += 0.125;
    }
    assert!(sum_w > 0.0, "no circle found along {angle_rad} rad");
    (sum_wd / sum_w, darkest.0)
}

#[test]
fn bound_circle_radius_is_b_times_the_scale() {
    let scene = bare_scene();
    let desired = [0.3, -0.2, 0.0];
    for (bound_m, violated) in [(0.5, false), (0.35, true), (0.2, false)] {
        let mut f = frame([-1.1, 0.8, 0.0], desired, [0.0; 8]);
        f.bound_m = bound_m;
        f.bound_violated = violated;
        let img = render(&scene, &f);
        let v = view(&scene, &f);
        let c_px = v.world_to_px([desired[0], desired[1]]);
        let expected_px = bound_m / MPP;
        // Straight down, right, diagonals: away from the heading tick (along +x, 26 px
        // long, inside the 40 px the search skips) and from the Slider (up-left).
        for angle in [0.0, -0.5, -1.0, -FRAC_PI_2, -2.3, -PI, 0.7] {
            let (r, colour) = radius_along_ray(&img, c_px, angle);
            assert!(
                (r - expected_px).abs() < 0.6,
                "b = {bound_m} m at {angle} rad: radius {r:.2} px, expected {expected_px:.2} px"
            );
            if violated {
                assert!(
                    colour[0] as i32 - colour[1] as i32 > 100,
                    "violated circle is red: {colour:?}"
                );
            } else {
                assert!(
                    colour[1] as i32 - colour[0] as i32 > 60,
                    "bound circle is teal: {colour:?}"
                );
            }
        }
    }
}

fn greenish(c: [u8; 3]) -> bool {
    c[1] as i32 - c[0] as i32 > 50 && c[1] as i32 - c[2] as i32 > 40
}

fn reddish(c: [u8; 3]) -> bool {
    c[0] as i32 - c[1] as i32 > 80 && c[0] as i32 - c[2] as i32 > 80
}

#[test]
fn payload_appears_when_attached_and_not_before() {
    let scene = bare_scene();
    let pose = [0.2, 0.1, 0.4];
    // Inside the box (payload 0 at (-0.11, 0) in the body) and inside the disk
    // (payload 1, radius 0.12 at the origin), away from the heading arrow.
    let box_probe = body_to_world(pose, [-0.11, 0.06]);
    let disk_probe = body_to_world(pose, [0.02, -0.09]);
    // Attached from frame 3 on (box) and frame 5 on (disk).
    for k in 0..7 {
        let mut f = frame(pose, [-1.0, 0.8, 0.0], [0.0; 8]);
        f.t_s = k as f64;
        if k >= 3 {
            f.attached_payloads.push(0);
        }
        if k >= 5 {
            f.attached_payloads.push(1);
        }
        let img = render(&scene, &f);
        let v = view(&scene, &f);
        let b = pixel_at(&img, &v, box_probe);
        let d = pixel_at(&img, &v, disk_probe);
        assert_eq!(greenish(b), k >= 3, "frame {k}: box probe {b:?}");
        assert_eq!(reddish(d), k >= 5, "frame {k}: disk probe {d:?}");
    }
}

#[test]
fn non_finite_input_is_refused_naming_the_field() {
    let scene = bare_scene();
    let good = frame([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0; 8]);
    let cases: Vec<(FrameDesc, &str)> = vec![
        (
            FrameDesc {
                pose_in_world: [0.0, 0.0, f64::NAN],
                ..good.clone()
            },
            "frame.pose_in_world[2]",
        ),
        (
            FrameDesc {
                bound_m: f64::INFINITY,
                ..good.clone()
            },
            "frame.bound_m",
        ),
        (
            FrameDesc {
                trail: vec![
                    slider_twin::render::TrailPoint {
                        pos_in_world_m: [0.0, 0.0],
                        phase: 0,
                    },
                    slider_twin::render::TrailPoint {
                        pos_in_world_m: [f64::NAN, 0.0],
                        phase: 0,
                    },
                ],
                ..good.clone()
            },
            "frame.trail[1].pos_in_world_m[0]",
        ),
        (
            FrameDesc {
                thrust_n: vec![0.0, 0.0, 0.0, f64::NEG_INFINITY, 0.0, 0.0, 0.0, 0.0],
                ..good.clone()
            },
            "frame.thrust_n[3]",
        ),
        (
            FrameDesc {
                t_s: f64::NAN,
                ..good.clone()
            },
            "frame.t_s",
        ),
    ];
    let mut o = offscreen(options());
    for (f, field) in cases {
        let err = o.render_image(&scene, &f).expect_err(field);
        assert!(
            matches!(err, OffscreenError::Render(RenderError::Input(_))),
            "{field}: {err}"
        );
        assert!(
            err.to_string().contains(field),
            "{field} not named in: {err}"
        );
    }
    let bad_scene = SceneStatic {
        desired_path_m: vec![[0.0, 0.0], [1.0, f64::NAN]],
        ..bare_scene()
    };
    let err = o.render_image(&bad_scene, &good).unwrap_err();
    assert!(
        err.to_string().contains("scene.desired_path_m[1][1]"),
        "{err}"
    );
    // The renderer still works after refusing.
    o.render_image(&scene, &good).unwrap();
}

#[test]
fn same_input_gives_the_same_bytes() {
    let scene = scene();
    let a = render_common::frame_at(30.0, [0.7, 0.0, 0.0, 0.35, 0.0, 0.0, 0.7, 0.0], false);
    let b = render_common::frame_at(70.0, [0.0; 8], true);
    let mut o = offscreen(RenderOptions::default());
    let first = o.render_image(&scene, &a).unwrap();
    let _other = o.render_image(&scene, &b).unwrap();
    let again = o.render_image(&scene, &a).unwrap();
    assert!(
        first.as_raw() == again.as_raw(),
        "frame bytes changed between renders"
    );
}

#[test]
fn srgb_target_gives_the_same_colours() {
    // A window surface is often sRGB: the renderer then writes linear colours, and the
    // bytes that come out must still be the colours asked for.
    let scene = scene();
    let f = render_common::frame_at(62.0, [0.0, 0.7, 0.0, 0.0, 0.0, 0.7, 0.0, 0.0], true);
    let mut o = offscreen(RenderOptions::default());
    let plain = o.render_image(&scene, &f).unwrap();
    let format = wgpu::TextureFormat::Rgba8UnormSrgb;
    let gpu = o.gpu.clone();
    let mut renderer = Renderer::new(&gpu.device, &gpu.queue, format, 4).unwrap();
    let mut target = OffscreenTarget::with_format(&gpu, 1280, 720, 4, format).unwrap();
    let mut bytes = Vec::new();
    target
        .render(
            &gpu,
            &mut renderer,
            &scene,
            &f,
            &RenderOptions::default(),
            &mut bytes,
        )
        .unwrap();
    let srgb = image::RgbaImage::from_raw(1280, 720, bytes).unwrap();
    let d = render_common::difference(&plain, &srgb);
    // Opaque areas (background, table, panels) agree; only blends and edges (antialiased
    // text among them), which mix in linear light on the sRGB target, may differ.
    for (x, y) in [(5, 5), (700, 100), (300, 20), (1270, 700)] {
        let (a, b) = (plain.get_pixel(x, y), srgb.get_pixel(x, y));
        assert!(
            (0..3).all(|c| a[c].abs_diff(b[c]) <= 1),
            "({x}, {y}): {a:?} vs {b:?}"
        );
    }
    assert!(d.mean < 1.0, "mean difference {:.3}", d.mean);
    // A renderer for one format refuses a target of another.
    let mut wrong = OffscreenTarget::with_format(&gpu, 64, 64, 4, OffscreenTarget::FORMAT).unwrap();
    let mut renderer_r8 =
        Renderer::new(&gpu.device, &gpu.queue, wgpu::TextureFormat::Bgra8Unorm, 4).unwrap();
    let err = wrong
        .render(
            &gpu,
            &mut renderer_r8,
            &scene,
            &f,
            &RenderOptions::default(),
            &mut Vec::new(),
        )
        .unwrap_err();
    assert!(err.to_string().contains("Bgra8Unorm"), "{err}");
}

#[test]
#[cfg(target_os = "linux")]
fn adapter_choice_is_reported_and_a_missing_one_is_a_clear_error() {
    let o = offscreen(options());
    assert_eq!(o.gpu.adapter.device_type, wgpu::DeviceType::Cpu);
    assert_eq!(o.gpu.adapter.backend, wgpu::Backend::Gl);
    assert!(o.gpu.msaa4, "{}", o.gpu.adapter);
    assert!(
        o.gpu.adapter.to_string().contains("Gl"),
        "{}",
        o.gpu.adapter
    );
    drop(o);
    // No DX12 on Linux: the error says what was looked for and what would help.
    let err = slider_twin::render::create_gpu(&GpuRequest::software_on(wgpu::Backends::DX12))
        .expect_err("no DX12 adapter here");
    assert!(matches!(err, GpuError::NoAdapter { .. }), "{err}");
    assert!(err.to_string().contains("llvmpipe"), "{err}");
}

/// A made-up 120 s log (no physics): the desired path is a 0.6 m circle, one lap per
/// 60 s; the Slider spirals from 0.56 m to 0.64 m radius (so its two laps do not overlap);
/// the position bound is 0.5 m until 48 s and `rho_ss` = 0.07 m from then on; the box is
/// on 30-60 s and the disk 75-100 s. The scenario (platform, payloads, `rho_ss`) is the
/// fixture's.
fn overview_replay() -> slider_twin::render::replay::Replay {
    use slider_twin::log::LogRecord;
    use slider_twin::render::replay::{DEFAULT_TABLE_SIZE_M, Replay};
    let scenario = slider_twin::scenario::Scenario::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/fixtures/short_run/scenario.toml"),
    )
    .unwrap();
    let on_circle = |r: f64, t: f64| {
        let a = std::f64::consts::TAU * t / 60.0;
        [r * a.cos(), r * a.sin(), 0.0]
    };
    let records: Vec<LogRecord> = (0..=1200)
        .map(|k| {
            let t = k as f64 * 0.1;
            let des = on_circle(0.6, t);
            let pose = on_circle(0.56 + 0.08 * t / 120.0, t);
            let b = if t < 48.0 { 0.5 } else { 0.07 };
            let payloads = if (30.0..60.0).contains(&t) {
                vec!["box".to_string()]
            } else if (75.0..100.0).contains(&t) {
                vec!["disk".to_string()]
            } else {
                Vec::new()
            };
            LogRecord {
                t_s: t,
                pose,
                vel: [0.0; 3],
                pose_des: des,
                e: [pose[0] - des[0], pose[1] - des[1], 0.0],
                ed: [0.0; 3],
                b: [b, b, 0.4],
                bd: [0.5, 0.5, 0.8],
                tau: [0.0; 3],
                wrench_body: [0.0; 3],
                thrust_n: [0.0; 8],
                gains: [None; 6],
                mass_kg: None,
                payloads,
            }
        })
        .collect();
    let path = records
        .iter()
        .map(|r| [r.pose_des[0], r.pose_des[1]])
        .collect();
    let mut replay = Replay::empty(&scenario.run_info(), path, DEFAULT_TABLE_SIZE_M);
    for r in records {
        replay.push(r).unwrap();
    }
    replay
}

fn is_rho_ss_ink(c: [u8; 3]) -> bool {
    // The dotted circle is dark grey (70, 70, 78), anti-aliased over the table.
    c.iter().all(|&v| v < 150) && c[0].abs_diff(c[1]) < 25 && c[2].abs_diff(c[0]) < 35
}

#[test]
fn overview_draws_dotted_steady_state_circles_along_the_desired_path_once_converged() {
    let replay = overview_replay();
    // From 48 s (converged) to 120 s in 12 steps of 6 s = 36 degrees of the circle; the
    // second pass over the first 108 degrees is skipped, and so is 0 degrees, where the
    // desired position is at the end (that circle is the frame's own).
    let centres = replay.overview_rho_ss_centres();
    assert_eq!(centres.len(), 9, "{centres:?}");
    let mut degrees: Vec<f64> = centres
        .iter()
        .map(|c| {
            assert!((c[0].hypot(c[1]) - 0.6).abs() < 1e-9, "{c:?} on the path");
            c[1].atan2(c[0]).to_degrees().rem_euclid(360.0)
        })
        .collect();
    degrees.sort_by(f64::total_cmp);
    let expected = [36.0, 72.0, 108.0, 144.0, 180.0, 216.0, 252.0, 288.0, 324.0];
    for (d, e) in degrees.iter().zip(expected) {
        assert!((d - e).abs() < 1e-6, "{degrees:?}");
    }

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("overview.png");
    let opts = RenderOptions::default();
    slider_twin::render::replay::render_overview(&replay, &mut offscreen(opts), &path).unwrap();
    let img = image::open(&path).unwrap().to_rgba8();
    let v = View::new(&opts.camera, &replay.scene, [0.0, 0.0], 1280, 720);
    let ink_share = |c: [f64; 2], r_px: f64| {
        let [cx, cy] = v.world_to_px(c);
        let n = 720;
        let ink = (0..n)
            .filter(|k| {
                let a = std::f64::consts::TAU * *k as f64 / n as f64;
                let p = img.get_pixel(
                    (cx + r_px * a.cos()).floor() as u32,
                    (cy - r_px * a.sin()).floor() as u32,
                );
                is_rho_ss_ink([p[0], p[1], p[2]])
            })
            .count();
        ink as f64 / n as f64
    };
    let r_px = 0.07 * v.px_per_m();
    // Every centre, and the last desired position, has a dotted circle of radius rho_ss:
    // dashes about half of the way round, and none at twice the radius.
    for c in centres.iter().copied().chain([[0.6, 0.0]]) {
        let on = ink_share(c, r_px);
        let off = ink_share(c, 2.0 * r_px);
        assert!(
            (0.3..0.7).contains(&on),
            "circle at {c:?}: {:.0} % of its ring is ink",
            100.0 * on
        );
        assert!(
            off < 0.15,
            "at {c:?}, twice rho_ss: {:.0} % ink",
            100.0 * off
        );
    }
    // Half-way between two centres the path has no circle.
    let between = |deg: f64| {
        let a = deg.to_radians();
        [0.6 * a.cos(), 0.6 * a.sin()]
    };
    assert!(ink_share(between(18.0), r_px) < 0.15);

    // The trail keeps its load-phase colours: unloaded at 110 s, box at 45 s, disk at 88 s.
    let trail_at = |t: f64| {
        let a = std::f64::consts::TAU * t / 60.0;
        let r = 0.56 + 0.08 * t / 120.0;
        let [x, y] = v.world_to_px([r * a.cos(), r * a.sin()]);
        let p = img.get_pixel(x.floor() as u32, y.floor() as u32);
        [p[0], p[1], p[2]]
    };
    let near = |c: [u8; 3], want: [u8; 4]| (0..3).all(|i| c[i].abs_diff(want[i]) < 40);
    let phase = slider_twin::render::phase_colour;
    assert!(near(trail_at(110.0), phase(0)), "{:?}", trail_at(110.0));
    assert!(near(trail_at(45.0), phase(1)), "{:?}", trail_at(45.0));
    assert!(near(trail_at(88.0), phase(2)), "{:?}", trail_at(88.0));
}
