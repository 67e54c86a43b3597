//! Synthetic casts built in memory from a known ocean, package motion and
//! instrument noise: the truth the profile tests compare with.

use ladcp_shear::{
    Bin, BottomTrack, Cast, Ensemble, HeadEnsemble, HeadSetup, ReferenceVelocity, ShipDisplacement,
    rotate,
};
use ladcp_units::UtcTime;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// What to synthesise.
#[derive(Clone)]
pub struct Spec {
    pub seed: u64,
    pub max_depth_m: f64,
    pub bottom_m: f64,
    pub uplooker: bool,
    pub navigation: bool,
    pub bottom_track: bool,
    /// Standard deviation of the bin noise, m/s (of every bin, or of the
    /// nearest with `decorrelating`).
    pub noise_m_s: f64,
    /// Correlation falling along the range, from 128 at the first bin by
    /// 4 counts per bin (68 at the last), and the noise growing as
    /// `128 / correlation` (a Doppler estimate's scatter grows as the echo
    /// decorrelates); otherwise correlation 110 and uniform noise.
    pub decorrelating: bool,
    /// A depth band (metres) where no bin has a velocity, as a layer of
    /// previous-ping interference removed by editing.
    pub gap_m: Option<(f64, f64)>,
    /// True heading minus measured heading, degrees, as a function of the
    /// measured heading: the data are rotated by its opposite.
    pub compass_error: fn(f64) -> f64,
    /// Reference velocities at these depths (exact truth).
    pub reference_depths_m: Vec<f64>,
}

impl Default for Spec {
    fn default() -> Self {
        Spec {
            seed: 1,
            max_depth_m: 1000.0,
            bottom_m: 1080.0,
            uplooker: true,
            navigation: true,
            bottom_track: true,
            noise_m_s: 0.03,
            decorrelating: false,
            gap_m: None,
            compass_error: |_| 0.0,
            reference_depths_m: Vec::new(),
        }
    }
}

/// The true ocean velocity (u, v) at depth z, m/s: a surface jet, a
/// baroclinic wave and a deep shear.
pub fn ocean(z: f64) -> (f64, f64) {
    let u =
        0.35 * (-z / 250.0).exp() + 0.08 * (2.0 * std::f64::consts::PI * z / 400.0).sin() - 0.05;
    let v = 0.25 * (2.0 * std::f64::consts::PI * z / 900.0).cos() - 0.1 * z / 1000.0;
    (u, v)
}

/// Ship drift (m/s) plus a package pendulum motion of period 240 s.
fn package(t: f64) -> (f64, f64) {
    let w = 2.0 * std::f64::consts::PI / 240.0;
    (0.15 + 0.1 * (w * t).sin(), -0.05 + 0.08 * (w * t).cos())
}

/// Exact integral of `package` from 0 to t.
fn package_integral(t: f64) -> (f64, f64) {
    let w = 2.0 * std::f64::consts::PI / 240.0;
    (
        0.15 * t + 0.1 * (1.0 - (w * t).cos()) / w,
        -0.05 * t + 0.08 * (w * t).sin() / w,
    )
}

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.random::<f64>().max(1e-300);
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

pub const CELL_M: f64 = 8.0;
const N_BINS: usize = 16;
const T0: f64 = 1.4e9;
const DT_S: f64 = 1.5;

/// Build the cast.
pub fn cast(spec: &Spec) -> Cast {
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    let speed = 1.0; // winch, m/s
    let t_turn = spec.max_depth_m / speed;
    let n = (2.0 * t_turn / DT_S) as usize;
    let mut ensembles = Vec::with_capacity(n + 1);
    let spin = 360.0 / (150.0 + 60.0 * rng.random::<f64>()); // degrees per second
    let h0 = 360.0 * rng.random::<f64>();
    for i in 0..=n {
        let t = i as f64 * DT_S;
        let depth = 5.0
            + if t <= t_turn {
                speed * t
            } else {
                speed * (2.0 * t_turn - t)
            };
        let (pu, pv) = package(t);
        let head = |down: bool, rng: &mut ChaCha8Rng| {
            let heading = (h0 + spin * t + 20.0 * (t / 37.0).sin()).rem_euclid(360.0);
            let err = (compass_error_of(spec))(heading);
            let (c, s) = ((-err).to_radians().cos(), (-err).to_radians().sin());
            let bins = (0..N_BINS)
                .map(|j| {
                    let range = CELL_M * (j as f64 + 1.5);
                    let z = if down { depth + range } else { depth - range };
                    let (ou, ov) = ocean(z);
                    let inside = z > 0.0
                        && z < spec.bottom_m
                        && spec.gap_m.is_none_or(|(top, bottom)| z < top || z > bottom);
                    let correlation = if spec.decorrelating {
                        128 - 4 * j as u8
                    } else {
                        110
                    };
                    let noise = if spec.decorrelating {
                        spec.noise_m_s * 128.0 / f64::from(correlation)
                    } else {
                        spec.noise_m_s
                    };
                    let (tu, tv) = (ou - pu + noise * normal(rng), ov - pv + noise * normal(rng));
                    let (mu, mv) = rotate(tu, tv, c, s);
                    Bin {
                        range_m: range,
                        depth_m: z,
                        u_m_s: if inside { mu } else { f64::NAN },
                        v_m_s: if inside { mv } else { f64::NAN },
                        w_m_s: 0.0,
                        err_m_s: 0.02 * normal(rng),
                        correlation,
                        percent_good: 100,
                        echo_counts: None,
                    }
                })
                .collect();
            let range = spec.bottom_m - depth;
            let bottom_track = (down && spec.bottom_track && range < 250.0).then(|| {
                let (bu, bv) = (-pu + 0.01 * normal(rng), -pv + 0.01 * normal(rng));
                let (mu, mv) = rotate(bu, bv, c, s);
                BottomTrack {
                    u_m_s: mu,
                    v_m_s: mv,
                    w_m_s: 0.0,
                    range_m: range,
                }
            });
            HeadEnsemble {
                heading_deg: heading,
                pitch_deg: 2.0 * (t / 11.0).sin(),
                roll_deg: 2.0 * (t / 13.0).cos(),
                bins,
                bottom_track,
            }
        };
        let down = Some(head(true, &mut rng));
        let up = spec.uplooker.then(|| head(false, &mut rng));
        ensembles.push(Ensemble {
            time: UtcTime(T0 + t),
            depth_m: depth,
            down,
            up,
        });
    }
    let t_end = n as f64 * DT_S;
    let (xe, xn) = package_integral(t_end);
    let (x0, y0) = package_integral(0.0);
    let setup = HeadSetup {
        beam_angle_deg: 20.0,
        cell_m: CELL_M,
        ping_interval_s: None,
    };
    Cast {
        down_setup: setup.clone(),
        up_setup: spec.uplooker.then_some(setup),
        ensembles,
        ship_displacement: spec.navigation.then_some(ShipDisplacement {
            east_m: xe - x0,
            north_m: xn - y0,
        }),
        reference: spec
            .reference_depths_m
            .iter()
            .map(|&z| {
                let (u, v) = ocean(z);
                ReferenceVelocity {
                    depth_m: z,
                    u_m_s: u,
                    v_m_s: v,
                    sigma_m_s: 0.02,
                }
            })
            .collect(),
    }
}

fn compass_error_of(spec: &Spec) -> fn(f64) -> f64 {
    spec.compass_error
}

/// RMS over the profile cells of the vector difference from the truth
/// averaged over each cell (8 m), m/s (per component, pooled).
pub fn rms_error(depth_m: &[f64], u: &[f64], v: &[f64], dz: f64) -> f64 {
    let mut ss = 0.0;
    for ((z, u), v) in depth_m.iter().zip(u).zip(v) {
        let (tu, tv) = cell_mean(*z, dz);
        ss += (u - tu).powi(2) + (v - tv).powi(2);
    }
    (ss / (2 * depth_m.len().max(1)) as f64).sqrt()
}

/// The true velocity averaged over the cell centred at z.
pub fn cell_mean(z: f64, dz: f64) -> (f64, f64) {
    let n = 16;
    let (mut su, mut sv) = (0.0, 0.0);
    for s in 0..n {
        let (u, v) = ocean(z - 0.5 * dz + dz * (s as f64 + 0.5) / n as f64);
        su += u;
        sv += v;
    }
    (su / n as f64, sv / n as f64)
}
