//! The physical ranges of a scenario's numbers that no single stage owns: times, the
//! platform, positions and speeds, the bounds of Eq. (6), the controllers' rates. Each is a
//! range a real air-bearing table can have, wide enough for any experiment the twin is
//! meant for (the LTU Slider is 4.5 kg on a table of a few metres, runs last minutes) and
//! narrow enough that no accepted number overflows a stage. The stages' own ranges
//! (`[measurement]`, `[actuators]`, `[disturbances]`, payloads) sit next to their code
//! ([`crate::mocap`], [`crate::actuation::thrusters`], [`crate::disturbance`],
//! [`crate::payload`]); README.md, section "Limits", lists them all.

/// Smallest physics step (s): 1 MHz, three decades below the valves' millisecond switching.
pub const MIN_PHYSICS_DT_S: f64 = 1e-6;
/// Largest physics step (s): 10 Hz; the valves are sampled at this step, and a coarser one
/// cannot resolve the relays' 10 ms class minimum on-time at all.
pub const MAX_PHYSICS_DT_S: f64 = 0.1;
/// Largest control period and PWM period (s): 1 Hz; the Slider's loop settles in tens of
/// seconds, a slower controller is not the experiment any more.
pub const MAX_CONTROL_PERIOD_S: f64 = 1.0;
/// Longest run (s): one hour, well beyond a tank of gas of the air bearings (minutes).
pub const MAX_DURATION_S: f64 = 3600.0;

/// Largest platform mass (kg): two hundred times the Slider's 4.5 kg.
pub const MAX_PLATFORM_MASS_KG: f64 = 1000.0;
/// Largest platform inertia about Z (kg m^2): 1000 kg spread over a 2 m square is ~ 700.
pub const MAX_PLATFORM_IZZ_KGM2: f64 = 1000.0;
/// Largest thrust of one thruster (N): a thousand times the Slider's 0.7 N.
pub const MAX_THRUST_N: f64 = 1000.0;
/// Largest footprint side and thruster offset from the body origin per axis (m): 25 times
/// the Slider's 0.4 m footprint.
pub const MAX_PLATFORM_SIZE_M: f64 = 10.0;
/// Largest thruster direction magnitude (deg): one turn either way.
pub const MAX_DIRECTION_DEG: f64 = 360.0;

/// Largest position coordinate (m), initial state and reference: a 200 m square, fifty
/// times the LTU table.
pub const MAX_POSITION_M: f64 = 100.0;
/// Largest heading magnitude (rad), initial state and reference: the heading is continuous
/// (not wrapped), about 160 turns keep its trigonometry well conditioned.
pub const MAX_HEADING_RAD: f64 = 1000.0;
/// Largest speed per axis (m/s), initial state and rate bounds: the Slider's 1.4 N give its
/// 4.5 kg 0.3 m/s^2, so 10 m/s is half a minute of full thrust, off any table.
pub const MAX_SPEED_MPS: f64 = 10.0;
/// Largest rotation rate (rad/s), initial state and rate bounds: 1.6 turns a second.
pub const MAX_RATE_RADPS: f64 = 10.0;
/// Largest heading bound of Eq. (6) (rad): the heading error is wrapped to `[-pi, pi]`, a
/// bound beyond one turn never binds.
pub const MAX_HEADING_BOUND_RAD: f64 = std::f64::consts::TAU;
/// Largest convergence rate of a bound of Eq. (6), a controller's sliding-surface pole
/// `Phi` and its adaptation leakage `eta`/`alpha` (1/s): 100/s is far faster than a
/// 10 Hz control loop can follow.
pub const MAX_RATE_PER_S: f64 = 100.0;
/// Largest natural frequency of the PD design (rad/s), as [`MAX_RATE_PER_S`].
pub const MAX_NATURAL_FREQUENCY_RADPS: f64 = 100.0;
/// Largest PD damping ratio: 100 times critical damping.
pub const MAX_DAMPING_RATIO: f64 = 100.0;

/// Range of an allocation weight (`R_T`, `Q` diagonals): only their ratios matter, and a
/// ratio beyond 1e12 leaves the quadratic programme ill-conditioned.
pub const WEIGHT_RANGE: (f64, f64) = (1e-6, 1e6);

/// Range of the circle reference's period (s): at least a second (a 1 m circle in 1 s is
/// 6 m/s, beyond the Slider), at most [`MAX_DURATION_S`] times 100.
pub const REFERENCE_PERIOD_RANGE_S: (f64, f64) = (1.0, 360_000.0);
