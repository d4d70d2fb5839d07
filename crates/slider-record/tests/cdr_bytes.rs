//! CDR checked against byte strings written out by hand from the rules (XCDR1, little
//! endian): a 4-byte encapsulation header `00 01 00 00`; then, counting offsets from the
//! first byte after it, each primitive aligned to its size (u32/i32/f32 to 4, f64 to 8)
//! with zero padding; a string is a u32 length that counts the NUL, the bytes, the NUL;
//! a sequence is a u32 count then its elements; `float64[36]` has no count. Each test
//! encodes with the project's encoder, compares with the literal, and decodes the
//! literal back.

use slider_record::cdr::{Cdr, CdrError};
use slider_record::ros::*;

const LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];
const ONE: [u8; 8] = [0, 0, 0, 0, 0, 0, 0xF0, 0x3F]; // 1.0 = 0x3FF0_0000_0000_0000
const TWO: [u8; 8] = [0, 0, 0, 0, 0, 0, 0x00, 0x40]; // 2.0 = 0x4000_0000_0000_0000
const HALF: [u8; 8] = [0, 0, 0, 0, 0, 0, 0xE0, 0x3F]; // 0.5 = 0x3FE0_0000_0000_0000
const ZERO: [u8; 8] = [0; 8];

fn cat(parts: &[&[u8]]) -> Vec<u8> {
    parts.concat()
}

fn check<T: Cdr + PartialEq + std::fmt::Debug>(v: &T, bytes: &[u8]) {
    assert_eq!(v.to_cdr(), bytes, "encoding of {v:?}");
    assert_eq!(&T::from_cdr(bytes).unwrap(), v, "decoding");
}

fn hdr(sec: i32, nanosec: u32, frame: &str) -> Header {
    Header {
        stamp: Time { sec, nanosec },
        frame_id: frame.into(),
    }
}

#[test]
fn string_is_length_with_nul_then_bytes_then_nul() {
    // body 0: u32 3 ("hi" + NUL); 4: 'h' 'i' 0 -> 7 bytes, 11 with the header
    check(
        &StringMsg { data: "hi".into() },
        &cat(&[&LE, &[3, 0, 0, 0], b"hi", &[0]]),
    );
}

#[test]
fn pose_stamped_pads_the_first_f64_to_offset_16() {
    // 0: sec 1; 4: nanosec 2; 8: len 2 ("w" + NUL); 12: 'w' 0; 14: 2 pad bytes;
    // 16: x 1.0; 24: y 2.0; 32: z 0; 40..64: qx qy qz 0; 64: qw 1.0; end 72
    let v = PoseStamped {
        header: hdr(1, 2, "w"),
        pose: Pose {
            position: Point {
                x: 1.0,
                y: 2.0,
                z: 0.0,
            },
            orientation: Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            },
        },
    };
    let bytes = cat(&[
        &LE,
        &[1, 0, 0, 0, 2, 0, 0, 0, 2, 0, 0, 0, b'w', 0, 0, 0],
        &ONE,
        &TWO,
        &ZERO,
        &ZERO,
        &ZERO,
        &ZERO,
        &ONE,
    ]);
    assert_eq!(bytes.len(), 76);
    check(&v, &bytes);
}

#[test]
fn float64_multi_array_layout_then_aligned_data() {
    // 0: dim count 1; 4: label len 2; 8: 'a' 0; 10: pad 2; 12: size 2; 16: stride 2;
    // 20: data_offset 0; 24: data count 2; 28: pad 4 (f64 to 8); 32: 1.5; 40: -2.0
    let v = Float64MultiArray {
        layout: MultiArrayLayout::one("a", 2),
        data: vec![1.5, -2.0],
    };
    let bytes = cat(&[
        &LE,
        &[1, 0, 0, 0, 2, 0, 0, 0, b'a', 0, 0, 0],
        &[2, 0, 0, 0, 2, 0, 0, 0, 0, 0, 0, 0, 2, 0, 0, 0, 0, 0, 0, 0],
        &[0, 0, 0, 0, 0, 0, 0xF8, 0x3F], // 1.5 = 0x3FF8_...
        &[0, 0, 0, 0, 0, 0, 0x00, 0xC0], // -2.0 = 0xC000_...
    ]);
    check(&v, &bytes);
}

#[test]
fn float32_and_byte_arrays() {
    // 0: no dims; 4: data_offset 0; 8: count 1; 12: 1.0f32 = 0x3F80_0000
    let f = Float32MultiArray {
        layout: MultiArrayLayout::default(),
        data: vec![1.0],
    };
    check(
        &f,
        &cat(&[
            &LE,
            &[0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0],
            &[0, 0, 0x80, 0x3F],
        ]),
    );
    // 0: no dims; 4: data_offset 0; 8: count 3; 12: 1 0 1 (octets, no alignment)
    let u = UInt8MultiArray {
        layout: MultiArrayLayout::default(),
        data: vec![1, 0, 1],
    };
    let bytes = cat(&[&LE, &[0, 0, 0, 0, 0, 0, 0, 0, 3, 0, 0, 0, 1, 0, 1]]);
    check(&u, &bytes);
    // ByteMultiArray's `byte` is an octet: the same bytes
    let b: ByteMultiArray = u.clone();
    check(&b, &bytes);
}

#[test]
fn wrench_stamped_with_an_empty_frame() {
    // 0: sec 0; 4: nanosec 0; 8: len 1 (the NUL alone); 12: NUL; 13: 3 pad;
    // 16: force 1 0 0; 40: torque 0 0 0.5; end 64
    let v = WrenchStamped {
        header: hdr(0, 0, ""),
        wrench: Wrench {
            force: Vector3 {
                x: 1.0,
                y: 0.0,
                z: 0.0,
            },
            torque: Vector3 {
                x: 0.0,
                y: 0.0,
                z: 0.5,
            },
        },
    };
    let bytes = cat(&[
        &LE,
        &[0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0],
        &ONE,
        &ZERO,
        &ZERO,
        &ZERO,
        &ZERO,
        &HALF,
    ]);
    check(&v, &bytes);
}

fn ts(frame: &str, child: &str) -> TransformStamped {
    TransformStamped {
        header: hdr(0, 0, frame),
        child_frame_id: child.into(),
        transform: Transform {
            translation: Vector3 {
                x: 1.0,
                y: 0.0,
                z: 0.0,
            },
            rotation: Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            },
        },
    }
}

#[test]
fn transform_stamped_and_tf_message() {
    // 0..8: stamp; 8: len 2; 12: 'w' 0; 14: pad 2; 16: len 2; 20: 's' 0; 22: pad 2;
    // 24: translation 1 0 0; 48: rotation 0 0 0 1; end 80
    let tail: Vec<u8> = cat(&[&ONE, &ZERO, &ZERO, &ZERO, &ZERO, &ZERO, &ONE]);
    let one = cat(&[
        &LE,
        &[0, 0, 0, 0, 0, 0, 0, 0, 2, 0, 0, 0, b'w', 0, 0, 0],
        &[2, 0, 0, 0, b's', 0, 0, 0],
        &tail,
    ]);
    check(&ts("w", "s"), &one);
    // TFMessage: 0: count 1; 4: sec; 8: nanosec; 12: len 2; 16: 'w' 0; 18: pad 2;
    // 20: len 2; 24: 's' 0; 26: pad 6 (to 32); 32: translation; 56: rotation; end 88
    let tf = TfMessage {
        transforms: vec![ts("w", "s")],
    };
    let bytes = cat(&[
        &LE,
        &[1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0],
        &[2, 0, 0, 0, b'w', 0, 0, 0, 2, 0, 0, 0, b's', 0],
        &[0, 0, 0, 0, 0, 0],
        &tail,
    ]);
    assert_eq!(bytes.len(), 4 + 88);
    check(&tf, &bytes);
}

#[test]
fn odometry_fixed_covariances_have_no_count() {
    // 0..8 stamp; 8: len 2 'w'; 14: pad 2; 16: len 2 'b'; 22: pad 2; 24: position (3 f64);
    // 48: orientation (4); 80: covariance 36 f64 (no count); 368: linear (3); 392:
    // angular (3); 416: covariance 36; end 704
    let v = Odometry {
        header: hdr(0, 0, "w"),
        child_frame_id: "b".into(),
        pose: PoseWithCovariance {
            pose: Pose {
                position: Point {
                    x: 2.0,
                    y: 0.0,
                    z: 0.0,
                },
                orientation: Quaternion {
                    x: 0.0,
                    y: 0.0,
                    z: 0.0,
                    w: 1.0,
                },
            },
            covariance: vec![0.0; 36],
        },
        twist: TwistWithCovariance {
            twist: Twist {
                linear: Vector3 {
                    x: 0.5,
                    y: 0.0,
                    z: 0.0,
                },
                angular: Vector3 {
                    x: 0.0,
                    y: 0.0,
                    z: 1.0,
                },
            },
            covariance: vec![0.0; 36],
        },
    };
    let mut bytes = cat(&[
        &LE,
        &[0, 0, 0, 0, 0, 0, 0, 0, 2, 0, 0, 0, b'w', 0, 0, 0],
        &[2, 0, 0, 0, b'b', 0, 0, 0],
        &TWO,
        &ZERO,
        &ZERO,
        &ZERO,
        &ZERO,
        &ZERO,
        &ONE,
    ]);
    bytes.extend(std::iter::repeat_n(0u8, 36 * 8));
    bytes.extend(cat(&[&HALF, &ZERO, &ZERO, &ZERO, &ZERO, &ONE]));
    bytes.extend(std::iter::repeat_n(0u8, 36 * 8));
    assert_eq!(bytes.len(), 4 + 704);
    check(&v, &bytes);
}

#[test]
fn big_endian_is_read_too() {
    // encapsulation 00 00: CDR_BE; sec 1 as 00 00 00 01; "hi"
    let b = cat(&[&[0, 0, 0, 0], &[0, 0, 0, 3], b"hi", &[0]]);
    assert_eq!(StringMsg::from_cdr(&b).unwrap().data, "hi");
}

#[test]
fn bad_bytes_are_typed_errors() {
    assert_eq!(
        StringMsg::from_cdr(&[0, 1]).unwrap_err(),
        CdrError::NoHeader { len: 2 }
    );
    assert_eq!(
        StringMsg::from_cdr(&[0, 7, 0, 0, 1, 0, 0, 0, 0]).unwrap_err(),
        CdrError::Encapsulation { kind: 7 }
    );
    // length 3 but only "hi" and no NUL
    assert!(matches!(
        StringMsg::from_cdr(&cat(&[&LE, &[3, 0, 0, 0], b"hi"])).unwrap_err(),
        CdrError::Truncated { at: 4, .. }
    ));
    // length 3, "hiX": no NUL
    assert!(matches!(
        StringMsg::from_cdr(&cat(&[&LE, &[3, 0, 0, 0], b"hiX"])).unwrap_err(),
        CdrError::BadString { at: 4, .. }
    ));
    // a billion f64 announced in 8 bytes
    assert!(matches!(
        Float64MultiArray::from_cdr(&cat(&[&LE, &[0; 8], &[0, 0xCA, 0x9A, 0x3B]])).unwrap_err(),
        CdrError::SequenceTooLong {
            count: 1_000_000_000,
            ..
        }
    ));
    // a pose cut inside its last f64
    let full = PoseStamped {
        header: hdr(1, 2, "w"),
        pose: Pose::planar([1.0, 2.0, 0.3]),
    }
    .to_cdr();
    assert!(matches!(
        PoseStamped::from_cdr(&full[..full.len() - 3]).unwrap_err(),
        CdrError::Truncated {
            at: 64,
            need: 8,
            left: 5
        }
    ));
}

#[test]
fn yaw_survives_the_quaternion() {
    for yaw in [0.0, 0.3, -1.2, 3.0, -3.1] {
        let q = Quaternion::from_yaw(yaw);
        assert!((q.yaw_rad() - yaw).abs() < 1e-15, "{yaw}");
    }
}
