//! The physical model of one cast: ocean, ship, winch, package motion and
//! attitude, all as closed-form functions of time (no numerical integration,
//! so every derivative is exact and every test can check it on paper).
//!
//! Time `t_s` is seconds since the cast start (true time). Horizontal
//! positions are metres east (`x`) and north (`y`) of the station position.

use std::f64::consts::TAU;

/// One harmonic term `amplitude * cos(TAU * s / period + phase_rad)` of a
/// variable `s` (time in s, or depth in m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Harmonic {
    /// Amplitude, in the unit of the quantity it builds.
    pub amplitude: f64,
    /// Period (s) or wavelength (m).
    pub period: f64,
    /// Phase, radians.
    pub phase_rad: f64,
}

impl Harmonic {
    fn omega(&self) -> f64 {
        TAU / self.period
    }

    /// The value at `s`.
    pub fn value(&self, s: f64) -> f64 {
        self.amplitude * (self.omega() * s + self.phase_rad).cos()
    }

    /// The integral from 0 to `s`.
    pub fn integral(&self, s: f64) -> f64 {
        self.amplitude / self.omega()
            * ((self.omega() * s + self.phase_rad).sin() - self.phase_rad.sin())
    }
}

fn sum(h: &[Harmonic], s: f64) -> f64 {
    h.iter().map(|h| h.value(s)).sum()
}

fn sum_integral(h: &[Harmonic], s: f64) -> f64 {
    h.iter().map(|h| h.integral(s)).sum()
}

/// A time-independent ocean velocity profile: barotropic, plus a
/// surface-intensified part decaying exponentially with depth, plus fine
/// structure (vertical harmonics of the depth).
#[derive(Clone, Debug, PartialEq)]
pub struct OceanProfile {
    /// Depth-independent velocity (u east, v north), m/s.
    pub barotropic_m_s: [f64; 2],
    /// Surface-intensified velocity at the surface (u, v), m/s.
    pub surface_m_s: [f64; 2],
    /// E-folding depth of the surface-intensified part, m.
    pub decay_m: f64,
    /// Fine structure of u: harmonics of depth (period = wavelength, m).
    pub fine_u: Vec<Harmonic>,
    /// Fine structure of v.
    pub fine_v: Vec<Harmonic>,
}

impl OceanProfile {
    /// Velocity (u, v) at `depth_m`, m/s.
    pub fn velocity(&self, depth_m: f64) -> [f64; 2] {
        let e = (-depth_m / self.decay_m).exp();
        [
            self.barotropic_m_s[0] + self.surface_m_s[0] * e + sum(&self.fine_u, depth_m),
            self.barotropic_m_s[1] + self.surface_m_s[1] * e + sum(&self.fine_v, depth_m),
        ]
    }

    /// A linear blend `(1 - f) * self + f * other` of the velocities at `depth_m`.
    pub fn blend(&self, other: &OceanProfile, f: f64, depth_m: f64) -> [f64; 2] {
        let a = self.velocity(depth_m);
        let b = other.velocity(depth_m);
        [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])]
    }
}

/// The ship on station: a mean drift plus slow fluctuations of its velocity
/// (station keeping, wind gusts), and the package following it on the wire.
#[derive(Clone, Debug, PartialEq)]
pub struct ShipMotion {
    /// Mean ship velocity over ground (u, v), m/s.
    pub mean_m_s: [f64; 2],
    /// Fluctuations of the ship's u, m/s.
    pub fluct_u: Vec<Harmonic>,
    /// Fluctuations of the ship's v, m/s.
    pub fluct_v: Vec<Harmonic>,
    /// Time constant of the package's first-order response to the ship's
    /// horizontal motion, s.
    pub lag_s: f64,
    /// Mean horizontal offset of the package from the ship (wire angle), m.
    pub wire_offset_m: [f64; 2],
}

impl ShipMotion {
    /// Ship position (x, y) relative to the station at `t_s`, m (the ship is
    /// on the station position at `t_s = 0`).
    pub fn ship_position(&self, t_s: f64) -> [f64; 2] {
        [
            self.mean_m_s[0] * t_s + sum_integral(&self.fluct_u, t_s),
            self.mean_m_s[1] * t_s + sum_integral(&self.fluct_v, t_s),
        ]
    }

    /// Ship velocity over ground at `t_s`, m/s.
    pub fn ship_velocity(&self, t_s: f64) -> [f64; 2] {
        [
            self.mean_m_s[0] + sum(&self.fluct_u, t_s),
            self.mean_m_s[1] + sum(&self.fluct_v, t_s),
        ]
    }

    /// Steady-state response of `dx/dt = (x_ship + offset - x) / lag` to one
    /// harmonic: gain and phase lag.
    fn response(&self, h: &Harmonic) -> (f64, f64) {
        let wt = h.omega() * self.lag_s;
        (1.0 / (1.0 + wt * wt).sqrt(), wt.atan())
    }

    fn lagged(&self, h: &[Harmonic]) -> Vec<Harmonic> {
        h.iter()
            .map(|h| {
                let (g, psi) = self.response(h);
                Harmonic {
                    amplitude: h.amplitude * g,
                    period: h.period,
                    phase_rad: h.phase_rad - psi,
                }
            })
            .collect()
    }

    /// Package position (x, y) at `t_s`, m: the steady-state solution of the
    /// first-order lag, so the package has been following the ship for long.
    pub fn package_position(&self, t_s: f64) -> [f64; 2] {
        let pos = |mean: f64, h: &[Harmonic], offset: f64| {
            let c: f64 = h
                .iter()
                .map(|h| h.amplitude / h.omega() * h.phase_rad.sin())
                .sum();
            let lagged: f64 = self
                .lagged(h)
                .iter()
                .map(|l| l.amplitude / l.omega() * (l.omega() * t_s + l.phase_rad).sin())
                .sum();
            offset + mean * (t_s - self.lag_s) + lagged - c
        };
        [
            pos(self.mean_m_s[0], &self.fluct_u, self.wire_offset_m[0]),
            pos(self.mean_m_s[1], &self.fluct_v, self.wire_offset_m[1]),
        ]
    }

    /// Package horizontal velocity over ground at `t_s`, m/s.
    pub fn package_velocity(&self, t_s: f64) -> [f64; 2] {
        [
            self.mean_m_s[0] + sum(&self.lagged(&self.fluct_u), t_s),
            self.mean_m_s[1] + sum(&self.lagged(&self.fluct_v), t_s),
        ]
    }
}

/// The winch: a piecewise schedule of wire speed (positive paying out, so
/// the package goes down), linear in time within each segment.
#[derive(Clone, Debug, PartialEq)]
pub struct Winch {
    /// (time s, depth m, speed m/s positive down) at each segment boundary.
    knots: Vec<[f64; 3]>,
}

/// How the winch lowers and raises the package.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WinchPlan {
    /// Depth where the cast starts and ends, m.
    pub surface_depth_m: f64,
    /// Soak depth (the package waits here before the down cast), m.
    pub soak_depth_m: f64,
    /// Soak duration, s.
    pub soak_s: f64,
    /// Deepest point of the winch, m.
    pub max_depth_m: f64,
    /// Down-cast wire speed, m/s.
    pub down_m_s: f64,
    /// Up-cast wire speed, m/s.
    pub up_m_s: f64,
    /// Time stopped at the deepest point, s.
    pub bottom_stop_s: f64,
    /// Acceleration and deceleration time of the winch, s.
    pub ramp_s: f64,
}

impl Winch {
    /// The schedule of a plan: to the soak depth at 0.5 m/s, soak, down to
    /// `max_depth_m`, stop, up to `surface_depth_m`, stop for 30 s.
    pub fn new(p: &WinchPlan) -> Self {
        let mut w = Winch {
            knots: vec![[0.0, p.surface_depth_m, 0.0]],
        };
        w.travel(p.soak_depth_m - p.surface_depth_m, 0.5, p.ramp_s.min(4.0));
        w.push(p.soak_s, 0.0);
        w.travel(p.max_depth_m - p.soak_depth_m, p.down_m_s, p.ramp_s);
        w.push(p.bottom_stop_s, 0.0);
        w.travel(p.surface_depth_m - p.max_depth_m, p.up_m_s, p.ramp_s);
        w.push(30.0, 0.0);
        w
    }

    fn push(&mut self, duration_s: f64, end_speed: f64) {
        if let Some(&[t, z, s]) = self.knots.last() {
            let duration_s = duration_s.max(0.0);
            self.knots.push([
                t + duration_s,
                z + 0.5 * (s + end_speed) * duration_s,
                end_speed,
            ]);
        }
    }

    /// Travel a signed distance with speed magnitude `speed` and ramps of
    /// `ramp_s` (shortened when the distance is too short for them).
    fn travel(&mut self, distance_m: f64, speed: f64, ramp_s: f64) {
        let v = speed.abs().copysign(distance_m);
        let d = distance_m.abs();
        let ramp_s = ramp_s.min(d / speed.abs());
        let cruise_s = (d - speed.abs() * ramp_s) / speed.abs();
        self.push(ramp_s, v);
        self.push(cruise_s, v);
        self.push(ramp_s, 0.0);
    }

    fn segment(&self, t_s: f64) -> Option<(&[f64; 3], &[f64; 3])> {
        let i = self.knots.partition_point(|k| k[0] <= t_s);
        match (self.knots.get(i.wrapping_sub(1)), self.knots.get(i)) {
            (Some(a), Some(b)) => Some((a, b)),
            _ => None,
        }
    }

    /// Total duration of the schedule, s.
    pub fn duration_s(&self) -> f64 {
        self.knots.last().map_or(0.0, |k| k[0])
    }

    /// Depth of the wire end at `t_s`, m (constant outside the schedule).
    pub fn depth_m(&self, t_s: f64) -> f64 {
        match self.segment(t_s) {
            Some((a, b)) => {
                let tau = t_s - a[0];
                let slope = (b[2] - a[2]) / (b[0] - a[0]);
                a[1] + a[2] * tau + 0.5 * slope * tau * tau
            }
            None if t_s <= 0.0 => self.knots.first().map_or(0.0, |k| k[1]),
            None => self.knots.last().map_or(0.0, |k| k[1]),
        }
    }

    /// Wire speed at `t_s`, m/s, positive down.
    pub fn speed_m_s(&self, t_s: f64) -> f64 {
        match self.segment(t_s) {
            Some((a, b)) => a[2] + (b[2] - a[2]) * (t_s - a[0]) / (b[0] - a[0]),
            None => 0.0,
        }
    }

    /// Deepest depth of the schedule, m.
    pub fn max_depth_m(&self) -> f64 {
        self.knots.iter().map(|k| k[1]).fold(f64::MIN, f64::max)
    }
}

/// How the package turns: a start heading, a steady rate, and harmonics.
#[derive(Clone, Debug, PartialEq)]
pub struct HeadingPattern {
    /// `spin`, `wander` or `vane` (weather-vaning near one heading).
    pub kind: &'static str,
    /// True (geographic) heading at `t_s = 0`, degrees.
    pub start_deg: f64,
    /// Steady turning rate, degrees per second (positive clockwise).
    pub rate_deg_s: f64,
    /// Harmonics added to the heading, degrees.
    pub harmonics: Vec<Harmonic>,
    /// A random walk added to the heading: its value (degrees) at `t_s = k *
    /// walk_step_s` for `k = 0, 1, ...`, linear in between and held after the
    /// last knot. Empty for none; the first knot is 0.
    pub walk_deg: Vec<f64>,
    /// Time between the random walk's knots, s.
    pub walk_step_s: f64,
}

impl HeadingPattern {
    /// True heading at `t_s`, degrees in [0, 360).
    pub fn heading_deg(&self, t_s: f64) -> f64 {
        let c: f64 = self.harmonics.iter().map(|h| h.value(0.0)).sum();
        (self.start_deg + self.rate_deg_s * t_s + sum(&self.harmonics, t_s) - c + self.walk(t_s))
            .rem_euclid(360.0)
    }

    /// The random walk at `t_s`, degrees (0 without one).
    pub fn walk(&self, t_s: f64) -> f64 {
        let (Some(&first), Some(&last)) = (self.walk_deg.first(), self.walk_deg.last()) else {
            return 0.0;
        };
        if self.walk_step_s.is_nan() || self.walk_step_s <= 0.0 || t_s <= 0.0 {
            return first;
        }
        let x = t_s / self.walk_step_s;
        let k = x.floor() as usize;
        match (self.walk_deg.get(k), self.walk_deg.get(k + 1)) {
            (Some(a), Some(b)) => a + (b - a) * (x - k as f64),
            _ => last,
        }
    }
}

/// The package's state at one instant (earth frame, true north).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PackageState {
    /// Depth, m, positive down.
    pub depth_m: f64,
    /// Velocity over ground (u east, v north, w up), m/s.
    pub velocity_m_s: [f64; 3],
    /// True (geographic) heading, degrees.
    pub heading_deg: f64,
    /// Pitch, degrees.
    pub pitch_deg: f64,
    /// Roll, degrees.
    pub roll_deg: f64,
}

/// One cast's motion: ship, package, winch, heave and attitude.
#[derive(Clone, Debug, PartialEq)]
pub struct CastMotion {
    /// Ship and package horizontal motion.
    pub ship: ShipMotion,
    /// The winch schedule.
    pub winch: Winch,
    /// Vertical velocity of the ship's heave, transmitted down the wire
    /// (harmonics of time, m/s, up positive).
    pub heave: Vec<Harmonic>,
    /// Heading.
    pub heading: HeadingPattern,
    /// Mean pitch, degrees, and its harmonics.
    pub pitch_mean_deg: f64,
    /// Pitch harmonics, degrees.
    pub pitch: Vec<Harmonic>,
    /// Mean roll, degrees.
    pub roll_mean_deg: f64,
    /// Roll harmonics, degrees.
    pub roll: Vec<Harmonic>,
}

impl CastMotion {
    /// The package at `t_s`.
    pub fn package(&self, t_s: f64) -> PackageState {
        let [u, v] = self.ship.package_velocity(t_s);
        PackageState {
            depth_m: self.winch.depth_m(t_s) - sum_integral(&self.heave, t_s),
            velocity_m_s: [u, v, -self.winch.speed_m_s(t_s) + sum(&self.heave, t_s)],
            heading_deg: self.heading.heading_deg(t_s),
            pitch_deg: self.pitch_mean_deg + sum(&self.pitch, t_s),
            roll_deg: self.roll_mean_deg + sum(&self.roll, t_s),
        }
    }

    /// Cast duration, s.
    pub fn duration_s(&self) -> f64 {
        self.winch.duration_s()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn h(amplitude: f64, period: f64, phase_rad: f64) -> Harmonic {
        Harmonic {
            amplitude,
            period,
            phase_rad,
        }
    }

    fn ship() -> ShipMotion {
        ShipMotion {
            mean_m_s: [0.3, -0.1],
            fluct_u: vec![h(0.08, 600.0, 0.4), h(0.03, 180.0, 2.0)],
            fluct_v: vec![h(0.05, 900.0, -1.0)],
            lag_s: 200.0,
            wire_offset_m: [20.0, -5.0],
        }
    }

    #[test]
    fn package_position_solves_the_lag_equation() {
        // Integrate dx/dt = (x_ship + offset - x) / lag with RK4 from the
        // analytic state at t = 0 and compare after an hour. RK4 with 1 s
        // steps on a 200 s time constant errs by ~(dt/lag)^4 of the motion:
        // far below the 1 mm tolerance.
        let s = ship();
        let mut x = s.package_position(0.0);
        let f = |t: f64, x: [f64; 2]| {
            let p = s.ship_position(t);
            [
                (p[0] + s.wire_offset_m[0] - x[0]) / s.lag_s,
                (p[1] + s.wire_offset_m[1] - x[1]) / s.lag_s,
            ]
        };
        let dt = 1.0;
        for i in 0..3600 {
            let t = f64::from(i) * dt;
            let k1 = f(t, x);
            let k2 = f(
                t + dt / 2.0,
                [x[0] + dt / 2.0 * k1[0], x[1] + dt / 2.0 * k1[1]],
            );
            let k3 = f(
                t + dt / 2.0,
                [x[0] + dt / 2.0 * k2[0], x[1] + dt / 2.0 * k2[1]],
            );
            let k4 = f(t + dt, [x[0] + dt * k3[0], x[1] + dt * k3[1]]);
            for c in 0..2 {
                x[c] += dt / 6.0 * (k1[c] + 2.0 * k2[c] + 2.0 * k3[c] + k4[c]);
            }
        }
        let a = s.package_position(3600.0);
        assert!((x[0] - a[0]).abs() < 1e-3 && (x[1] - a[1]).abs() < 1e-3);
    }

    #[test]
    fn velocities_are_derivatives_of_positions() {
        // Central differences over 0.01 s err by ~(dt^2/6) * x''' ~ 1e-9 m/s.
        let s = ship();
        let d = 0.005;
        for t in [10.0, 500.0, 2000.0] {
            let (a, b) = (s.package_position(t - d), s.package_position(t + d));
            let v = s.package_velocity(t);
            assert!(((b[0] - a[0]) / (2.0 * d) - v[0]).abs() < 1e-7);
            assert!(((b[1] - a[1]) / (2.0 * d) - v[1]).abs() < 1e-7);
            let (a, b) = (s.ship_position(t - d), s.ship_position(t + d));
            let v = s.ship_velocity(t);
            assert!(((b[0] - a[0]) / (2.0 * d) - v[0]).abs() < 1e-7);
        }
        assert_eq!(s.ship_position(0.0), [0.0, 0.0]);
    }

    #[test]
    fn winch_reaches_its_depths_and_its_speed_is_the_depth_rate() {
        let plan = WinchPlan {
            surface_depth_m: 3.0,
            soak_depth_m: 10.0,
            soak_s: 90.0,
            max_depth_m: 487.0,
            down_m_s: 1.0,
            up_m_s: 1.2,
            bottom_stop_s: 60.0,
            ramp_s: 30.0,
        };
        let w = Winch::new(&plan);
        assert!((w.max_depth_m() - 487.0).abs() < 1e-9);
        assert!((w.depth_m(w.duration_s()) - 3.0).abs() < 1e-9);
        // Down 477 m at 1 m/s with 30 s ramps takes 477 s plus one ramp time
        // (two half-speed ramps); up likewise at 1.2 m/s; plus the 18 s to
        // the soak depth (7 m at 0.5 m/s with 4 s ramps), the soak, the stop
        // and the final 30 s.
        let expect = 18.0 + 90.0 + (477.0 + 30.0) + 60.0 + (484.0 / 1.2 + 30.0) + 30.0;
        assert!((w.duration_s() - expect).abs() < 1e-9, "{}", w.duration_s());
        let d = 0.01;
        for k in 1..200 {
            let t = w.duration_s() * f64::from(k) / 200.0;
            let rate = (w.depth_m(t + d) - w.depth_m(t - d)) / (2.0 * d);
            // Speed is continuous and piecewise linear: the central difference
            // is exact away from knots and within d * (jump in slope) at one.
            assert!((rate - w.speed_m_s(t)).abs() < 1e-3, "t {t}");
            assert!(w.speed_m_s(t).abs() <= 1.2 + 1e-12);
        }
    }

    #[test]
    fn spinning_heading_turns_once_per_period() {
        let p = HeadingPattern {
            kind: "spin",
            start_deg: 350.0,
            rate_deg_s: 360.0 / 120.0,
            harmonics: vec![h(5.0, 17.0, 0.3)],
            walk_deg: Vec::new(),
            walk_step_s: 0.0,
        };
        assert!((p.heading_deg(0.0) - 350.0).abs() < 1e-9);
        // After one wobble-free period the heading is back up to the wobble.
        let back = p.heading_deg(120.0 * 17.0);
        assert!((back - 350.0).abs() < 1e-6);
    }

    #[test]
    fn ocean_profile_parts_add_up() {
        let o = OceanProfile {
            barotropic_m_s: [0.05, -0.02],
            surface_m_s: [0.2, 0.1],
            decay_m: 200.0,
            fine_u: vec![h(0.02, 100.0, 0.0)],
            fine_v: vec![],
        };
        let at = o.velocity(200.0);
        assert!((at[0] - (0.05 + 0.2 / std::f64::consts::E + 0.02)).abs() < 1e-12);
        assert!((at[1] - (-0.02 + 0.1 / std::f64::consts::E)).abs() < 1e-12);
    }
}
