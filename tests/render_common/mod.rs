//! Shared by the `tests/render_*.rs` files: a hand-made scene of the LTU Slider, one
//! headless renderer per test binary on a pinned software adapter, and image comparison.
#![allow(dead_code)]

use slider_twin::render::{
    FrameDesc, GpuRequest, Offscreen, PayloadGeom, PayloadShape, RenderOptions, SceneStatic,
    ThrusterGeom, TrailPoint,
};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard, OnceLock};

/// The thruster layout of docs/platform.md: (force direction, position) in the body frame.
pub const LAYOUT: [([f64; 2], [f64; 2]); 8] = [
    ([-1.0, 0.0], [0.14, -0.14]),
    ([0.0, 1.0], [0.14, -0.14]),
    ([1.0, 0.0], [-0.14, -0.14]),
    ([0.0, 1.0], [-0.14, -0.14]),
    ([1.0, 0.0], [-0.14, 0.14]),
    ([0.0, -1.0], [-0.14, 0.14]),
    ([-1.0, 0.0], [0.14, 0.14]),
    ([0.0, -1.0], [0.14, 0.14]),
];

pub const THRUST_MAX_N: f64 = 0.7;

/// Radius (m) and period (s) of the hand-made circular reference.
pub const CIRCLE_R_M: f64 = 1.2;
pub const CIRCLE_T_S: f64 = 60.0;

pub fn desired_pose(t_s: f64) -> [f64; 3] {
    let w = std::f64::consts::TAU / CIRCLE_T_S;
    let a = -std::f64::consts::FRAC_PI_2 + w * t_s;
    [
        CIRCLE_R_M * a.cos(),
        CIRCLE_R_M * a.sin(),
        a + std::f64::consts::FRAC_PI_2,
    ]
}

/// A made-up actual motion: converges onto the circle from (-1.5, -1.45) with a wobble.
pub fn actual_pose(t_s: f64) -> [f64; 3] {
    let d = desired_pose(t_s);
    let decay = (-t_s / 5.0).exp();
    let d0 = desired_pose(0.0);
    let e0 = [-1.5 - d0[0], -1.45 - d0[1]];
    let wob = 0.035 * (0.7 * t_s).sin() * (1.0 - 0.6 * decay);
    [
        d[0] + e0[0] * decay + wob,
        d[1] + e0[1] * decay + 0.6 * wob * (0.45 * t_s).cos(),
        d[2] - 0.9 * decay + 0.06 * (0.5 * t_s).sin(),
    ]
}

/// The paper's schedule: payload 1 40-87 s, payload 2 102-150 s.
pub fn phase_at(t_s: f64) -> u8 {
    if (40.0..87.0).contains(&t_s) {
        1
    } else if (102.0..150.0).contains(&t_s) {
        2
    } else {
        0
    }
}

/// `b(t)` of Eq. (6a) with rho_0 = 0.7 m, rho_ss = 0.07 m, alpha = 0.05.
pub fn bound_m(t_s: f64) -> f64 {
    (0.7 - 0.07) * (-0.05 * t_s).exp() + 0.07
}

pub fn scene() -> SceneStatic {
    let n = 240;
    SceneStatic {
        table_size_m: [4.0, 4.0],
        footprint_m: [0.4, 0.4],
        thrusters: LAYOUT
            .iter()
            .map(|&(f, p)| ThrusterGeom {
                pos_in_body_m: p,
                force_dir_in_body: f,
            })
            .collect(),
        payloads: vec![
            PayloadGeom {
                name: "payload 1 (box)".into(),
                shape: PayloadShape::Box {
                    size_m: [0.12, 0.17],
                },
                pos_in_body_m: [-0.11, 0.0],
                angle_in_body_rad: 0.0,
                colour_index: 1,
            },
            PayloadGeom {
                name: "payload 2 (disk)".into(),
                shape: PayloadShape::Disk { radius_m: 0.12 },
                pos_in_body_m: [0.0, 0.0],
                angle_in_body_rad: 0.0,
                colour_index: 2,
            },
        ],
        desired_path_m: (0..=n)
            .map(|k| {
                let p = desired_pose(CIRCLE_T_S * k as f64 / n as f64);
                [p[0], p[1]]
            })
            .collect(),
        rho_ss_m: 0.07,
        controller_name: "BLF".into(),
        scenario_name: "tracking with payloads".into(),
        thrust_max_n: THRUST_MAX_N,
        contact: Default::default(),
    }
}

/// The frame at `t_s` with the given thrusts. With `push_out`, a disturbance over the
/// last 2 s pushes the Slider outside `b(t)` (the bound circle then turns red).
pub fn frame_at(t_s: f64, thrust_n: [f64; 8], push_out: bool) -> FrameDesc {
    // The disturbance: 1.5 b(t) along a fixed direction, ramped in smoothly.
    let extra = |t: f64| -> [f64; 2] {
        if !push_out {
            return [0.0, 0.0];
        }
        let u = ((t - (t_s - 2.0)) / 2.0).clamp(0.0, 1.0);
        let k = 1.5 * bound_m(t_s) * u * u * (3.0 - 2.0 * u);
        [k * 0.6, k * -0.8]
    };
    let pose_at = |t: f64| {
        let p = actual_pose(t);
        let e = extra(t);
        [p[0] + e[0], p[1] + e[1], p[2]]
    };
    let steps = (t_s * 10.0).round() as usize;
    let trail = (0..=steps)
        .map(|k| {
            let t = k as f64 * 0.1;
            let p = pose_at(t);
            TrailPoint {
                pos_in_world_m: [p[0], p[1]],
                phase: phase_at(t),
            }
        })
        .collect();
    let pose = pose_at(t_s);
    let des = desired_pose(t_s);
    let err = (pose[0] - des[0]).hypot(pose[1] - des[1]);
    let attached = match phase_at(t_s) {
        1 => vec![0],
        2 => vec![1],
        _ => vec![],
    };
    FrameDesc {
        t_s,
        pose_in_world: pose,
        desired_pose_in_world: des,
        trail,
        bound_m: bound_m(t_s),
        bound_violated: err > bound_m(t_s),
        rho_ss_centres_in_world_m: Vec::new(),
        thrust_n: thrust_n.to_vec(),
        attached_payloads: attached,
        hud_lines: vec![
            format!("|e| = {err:.3} m"),
            format!("b(t) = {:.3} m", bound_m(t_s)),
            format!("heading err = {:+.3} rad", pose[2] - des[2]),
            format!("thrust = {:.1} N", thrust_n.iter().sum::<f64>()),
        ],
        contact: Default::default(),
    }
}

/// One renderer per test binary: GL backend, software adapter only (llvmpipe), so
/// pictures are reproducible. Tests take turns through the mutex.
pub fn offscreen(options: RenderOptions) -> MutexGuard<'static, Offscreen> {
    static GPU: OnceLock<Mutex<Offscreen>> = OnceLock::new();
    let m = GPU.get_or_init(|| {
        let o = Offscreen::new(&GpuRequest::software_on(wgpu::Backends::GL), options)
            .unwrap_or_else(|e| panic!("headless renderer: {e}"));
        eprintln!("adapter: {}", o.gpu.adapter);
        Mutex::new(o)
    });
    let mut g = m.lock().unwrap_or_else(|p| p.into_inner());
    g.set_options(options).expect("options");
    g
}

pub fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

/// How far two pictures are apart: per pixel the largest channel difference.
pub struct Difference {
    /// Mean over pixels of the per-pixel difference (0..255).
    pub mean: f64,
    /// Largest per-pixel difference (0..255).
    pub max: u8,
    /// Pixels whose difference is over 16.
    pub over_16: usize,
    /// Per pixel, row by row, the largest channel difference (0..255).
    pub per_pixel: Vec<u8>,
    pub diff_image: image::RgbaImage,
}

pub fn difference(a: &image::RgbaImage, b: &image::RgbaImage) -> Difference {
    assert_eq!(a.dimensions(), b.dimensions(), "image sizes differ");
    let mut sum = 0u64;
    let mut max = 0u8;
    let mut over_16 = 0;
    let mut per_pixel = Vec::with_capacity(a.pixels().len());
    let mut diff_image = image::RgbaImage::new(a.width(), a.height());
    for ((pa, pb), pd) in a.pixels().zip(b.pixels()).zip(diff_image.pixels_mut()) {
        let d = (0..4).map(|c| pa[c].abs_diff(pb[c])).max().unwrap_or(0);
        per_pixel.push(d);
        sum += u64::from(d);
        max = max.max(d);
        if d > 16 {
            over_16 += 1;
        }
        // Dimmed reference with the differences in red, amplified.
        let g = (pa[0] as u16 + pa[1] as u16 + pa[2] as u16) / 12;
        *pd = if d == 0 {
            image::Rgba([g as u8, g as u8, g as u8, 255])
        } else {
            image::Rgba([255, 255u8.saturating_sub(d.saturating_mul(4)), 0, 255])
        };
    }
    Difference {
        mean: sum as f64 / (a.width() as f64 * a.height() as f64),
        max,
        over_16,
        per_pixel,
        diff_image,
    }
}

/// A pixel whose largest channel difference from the reference is over this (of 255) is
/// "off".
pub const GOLDEN_PIXEL_TOL: u8 = 24;
/// At most this many pixels of a golden may be off. Measured on this machine (Mesa
/// 22.3.6, `measure_golden_differences`): GL/llvmpipe run to run and Vulkan/lavapipe
/// against the GL references differ in 0 pixels (max difference 0). The smallest real
/// break measured on the 2.5 s frame makes 124 pixels off (one HUD glyph changed; the
/// grid missing), a payload missing 761, the Slider 1 px away 827, the bound at 0.98 b
/// 3014: 64 is half the smallest, room for a few dozen edge pixels of another driver build.
pub const GOLDEN_MAX_PIXELS_OVER: usize = 64;
/// Mean over pixels of the per-pixel difference allowed (0..255 scale). Measured 0.0000
/// between runs and backends; the grid missing, whose lines differ from the table by
/// less than 24, moves the mean by 0.27, so 0.1 sees it.
pub const GOLDEN_MEAN_TOL: f64 = 0.1;

/// Compares each `(name, actual)` with `tests/golden/<name>.png`: at most
/// [`GOLDEN_MAX_PIXELS_OVER`] pixels more than [`GOLDEN_PIXEL_TOL`] off and a mean
/// difference of at most [`GOLDEN_MEAN_TOL`]. On failure it writes `<name>-actual.png`
/// and `<name>-diff.png` beside the reference and panics with the numbers of every
/// picture that failed.
///
/// With `UPDATE_GOLDEN=1` it writes every reference instead and then fails, saying so: a
/// run that rewrote the references compared nothing, so it must not pass.
pub fn check_goldens(items: &[(&str, &image::RgbaImage)]) {
    let dir = golden_dir();
    let paths = |name: &str| {
        (
            dir.join(format!("{name}.png")),
            dir.join(format!("{name}-actual.png")),
            dir.join(format!("{name}-diff.png")),
        )
    };
    if std::env::var_os("UPDATE_GOLDEN").is_some_and(|v| v == "1") {
        std::fs::create_dir_all(&dir).unwrap();
        let mut written = Vec::new();
        for (name, actual) in items {
            let (reference, actual_path, diff_path) = paths(name);
            actual.save(&reference).unwrap();
            let _ = std::fs::remove_file(&actual_path);
            let _ = std::fs::remove_file(&diff_path);
            written.push(reference.display().to_string());
        }
        panic!(
            "UPDATE_GOLDEN=1: wrote {} and compared nothing; look at the new pictures, then \
             run the tests again without UPDATE_GOLDEN",
            written.join(", ")
        );
    }
    let mut failures = Vec::new();
    for (name, actual) in items {
        let (reference, actual_path, diff_path) = paths(name);
        let expected = match image::open(&reference) {
            Ok(i) => i.to_rgba8(),
            Err(e) => {
                actual.save(&actual_path).unwrap();
                failures.push(format!(
                    "no golden image {} ({e}); wrote {}; run with UPDATE_GOLDEN=1 to accept it",
                    reference.display(),
                    actual_path.display()
                ));
                continue;
            }
        };
        if expected.dimensions() != actual.dimensions() {
            failures.push(format!(
                "{name}: size {:?}, the reference's {:?}",
                actual.dimensions(),
                expected.dimensions()
            ));
            continue;
        }
        let d = difference(&expected, actual);
        let off = d
            .per_pixel
            .iter()
            .filter(|&&p| p > GOLDEN_PIXEL_TOL)
            .count();
        eprintln!(
            "{name}: mean diff {:.4}, max diff {}, {off} pixels over {GOLDEN_PIXEL_TOL}",
            d.mean, d.max
        );
        if d.mean > GOLDEN_MEAN_TOL || off > GOLDEN_MAX_PIXELS_OVER {
            actual.save(&actual_path).unwrap();
            d.diff_image.save(&diff_path).unwrap();
            failures.push(format!(
                "{name}: differs from {}: {off} pixels over {GOLDEN_PIXEL_TOL}/255 (at most \
                 {GOLDEN_MAX_PIXELS_OVER}), mean {:.4} (at most {GOLDEN_MEAN_TOL}); wrote {} and {}",
                reference.display(),
                d.mean,
                actual_path.display(),
                diff_path.display()
            ));
        } else {
            let _ = std::fs::remove_file(&actual_path);
            let _ = std::fs::remove_file(&diff_path);
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
