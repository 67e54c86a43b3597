//! The ADCPs: what one ping of a Workhorse on the package measures, written
//! as a PD0 ensemble through `ladcp-rdi`'s geometry and types.

use ladcp_compass::{Attitude as CompassAttitude, CompassModel};
use ladcp_rdi::{
    Attitude, BAD_VELOCITY, BeamGeometry, BottomTrack, CellBeam, Ensemble, FixedLeader, Rotation,
    VariableLeader,
};
use ladcp_units::UtcTime;
use rand_chacha::ChaCha8Rng;

use crate::SimError;
use crate::model::PackageState;
use crate::scenario::{CastSpec, Frame, gauss};

/// One ADCP's configuration and acoustic behaviour.
#[derive(Clone, Debug, PartialEq)]
pub struct Instrument {
    /// Nominal frequency, kHz (150 or 300).
    pub frequency_khz: u32,
    /// Transducer facing up.
    pub up: bool,
    /// Depth cells.
    pub n_cells: u8,
    /// Cell length, m.
    pub cell_m: f64,
    /// Blank after transmit, m.
    pub blank_m: f64,
    /// Distance to the centre of cell 1, m.
    pub bin1_m: f64,
    /// Range of good data in good scattering near the surface, m.
    pub range_surface_m: f64,
    /// Fraction of that range left in the deep ocean (scattering decreases with depth).
    pub range_deep_fraction: f64,
    /// Single-ping beam velocity noise at full correlation, m/s.
    pub noise_m_s: f64,
    /// Echo intensity near the transducer, counts.
    pub echo_near: f64,
    /// Echo intensity noise floor, counts.
    pub echo_floor: f64,
    /// E-folding range of the echo above the floor, m.
    pub echo_decay_m: f64,
    /// Serial number written in the fixed leader.
    pub serial: u32,
    /// Heading of the instrument's forward axis (beam 3) clockwise from the
    /// package's forward axis, degrees: how it is mounted on the package.
    pub mount_deg: f64,
    /// The sound speed the instrument assumes, m/s (`EC`, with `EZ0`); `None`:
    /// computed by the instrument from its own temperature sensor at
    /// salinity 35 and zero depth (`EZ1` with `ES35`, `ED0`).
    pub sound_speed_m_s: Option<f64>,
    /// Previous-ping interference: where the previous ping's echo from the
    /// boundary the instrument faces arrives during this ping's listening,
    /// its cells' echo is this many counts higher, their correlation high
    /// and their velocity mostly the boundary's (as side lobes). 0: none
    /// (the default).
    pub previous_ping_echo_counts: f64,
    /// A constant error of the instrument's compass, degrees clockwise,
    /// added to every heading it reads (a calibration of its own; the
    /// package field's error is the cruise's compass model). 0: none (the
    /// default). Two heads whose biases differ have an up/down compass
    /// offset to find.
    pub compass_bias_deg: f64,
}

/// The Janus beam angle of Workhorse LADCPs, degrees.
pub const BEAM_ANGLE_DEG: f64 = 20.0;

/// Bottom tracking works within this height above the bottom, m.
pub const BOTTOM_TRACK_RANGE_M: f64 = 300.0;

/// Correlation threshold (the fixed leader's WC), counts.
const LOW_CORRELATION: f64 = 64.0;

impl Instrument {
    /// A down-looking Workhorse 150 kHz with 16 m cells, set up as the
    /// AB1705 master (blank 16 m, cell 1 at 32.33 m).
    pub fn wh150(n_cells: u8) -> Self {
        Instrument {
            frequency_khz: 150,
            up: false,
            n_cells,
            cell_m: 16.0,
            blank_m: 16.0,
            bin1_m: 32.33,
            range_surface_m: 250.0,
            range_deep_fraction: 0.6,
            noise_m_s: 0.04,
            echo_near: 178.0,
            echo_floor: 62.0,
            echo_decay_m: 220.0,
            serial: 18145,
            mount_deg: 0.0,
            sound_speed_m_s: Some(1500.0),
            previous_ping_echo_counts: 0.0,
            compass_bias_deg: 0.0,
        }
    }

    /// An up-looking Workhorse 300 kHz with 20 cells of 8 m, set up as the
    /// AB1705 slave (blank 0, cell 1 at 8.26 m).
    pub fn wh300() -> Self {
        Instrument {
            frequency_khz: 300,
            up: true,
            n_cells: 20,
            cell_m: 8.0,
            blank_m: 0.0,
            bin1_m: 8.26,
            range_surface_m: 130.0,
            range_deep_fraction: 0.6,
            noise_m_s: 0.04,
            echo_near: 165.0,
            echo_floor: 70.0,
            echo_decay_m: 55.0,
            serial: 13493,
            mount_deg: 0.0,
            sound_speed_m_s: Some(1500.0),
            previous_ping_echo_counts: 0.0,
            compass_bias_deg: 0.0,
        }
    }

    fn geometry(&self) -> BeamGeometry {
        BeamGeometry {
            beam_angle_deg: BEAM_ANGLE_DEG,
            convex: true,
        }
    }

    /// Outward unit vectors of the four beams in instrument coordinates,
    /// taken from `ladcp-rdi`'s transform: a beam velocity is minus the
    /// projection of the water velocity on the outward beam direction, so
    /// column `j` of the instrument-to-beam map is minus component `j`.
    pub fn beam_directions(&self) -> [[f64; 3]; 4] {
        let g = self.geometry();
        let cols = [0, 1, 2].map(|j| {
            let mut e = [0.0; 4];
            e[j] = 1.0;
            g.instrument_to_beam(e)
        });
        [0, 1, 2, 3].map(|b| [-cols[0][b], -cols[1][b], -cols[2][b]])
    }

    /// Distance along the instrument axis to the centre of cell `k`, m.
    pub fn cell_distance_m(&self, k: usize) -> f64 {
        self.bin1_m + self.cell_m * k as f64
    }

    fn fixed_leader(&self, frame: Frame) -> FixedLeader {
        let freq_bits: u16 = match self.frequency_khz {
            75 => 0,
            150 => 1,
            300 => 2,
            600 => 3,
            _ => 4,
        };
        // LSB: frequency, convex (bit 3), head attached (bit 6), up (bit 7);
        // MSB: 20-degree beams (01), 4-beam Janus (0100).
        let lsb = freq_bits | 0x08 | 0x40 | if self.up { 0x80 } else { 0 };
        let coord = match frame {
            Frame::Beam => 0x04,
            Frame::Earth => 0x1C,
        };
        FixedLeader {
            fw_version: 50,
            fw_revision: 40,
            system_config: lsb | (0x41 << 8),
            real_sim_flag: 0,
            lag_length: if self.up { 9 } else { 6 },
            n_beams: 4,
            n_cells: self.n_cells,
            pings_per_ensemble: 1,
            cell_size_cm: (self.cell_m * 100.0).round() as u16,
            blank_cm: (self.blank_m * 100.0).round() as u16,
            profiling_mode: 1,
            low_corr_threshold: LOW_CORRELATION as u8,
            code_reps: if self.up { 25 } else { 37 },
            percent_good_min: 0,
            error_velocity_max_mm_s: 2000,
            time_per_ping: [0, 0, 0],
            coord_transform: coord,
            heading_alignment_cdeg: 0,
            heading_bias_cdeg: 0,
            sensor_source: 29,
            sensors_available: 61,
            bin1_distance_cm: (self.bin1_m * 100.0).round() as u16,
            xmit_pulse_cm: (self.cell_m * 101.4).round() as u16,
            ref_layer: [1, 5],
            false_target_threshold: 50,
            spare_39: 0,
            xmit_lag_cm: if self.up { 33 } else { 44 },
            cpu_board_serial: Some([0x3d, 0, 0, 6, 0xf6, 5, 0xfb, 9]),
            system_bandwidth: Some(1),
            system_power: Some(255),
            spare_53: Some(0),
            serial_number: Some(self.serial),
            beam_angle: Some(BEAM_ANGLE_DEG as u8),
            ..FixedLeader::default()
        }
    }
}

/// What one ping saw, for the truth and the tests.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PingTruth {
    /// True time of the ping.
    pub time: UtcTime,
    /// The package.
    pub state: PackageState,
    /// Declination at the cast, degrees east.
    pub declination_deg: f64,
    /// True magnetic heading of the instrument (the package's true heading
    /// plus the instrument's mounting, minus declination), degrees.
    pub magnetic_heading_deg: f64,
    /// Heading the compass reads (noise-free), degrees.
    pub measured_heading_deg: f64,
}

/// The context in which an instrument pings during one cast.
pub(crate) struct PingContext<'a> {
    pub cast: &'a CastSpec,
    pub compass: &'a CompassModel,
    pub declination_deg: f64,
    pub frame: Frame,
    pub noise: bool,
    /// Seconds between pings.
    pub ping_interval_s: f64,
}

fn clamp_u8(x: f64) -> u8 {
    x.round().clamp(0.0, 255.0) as u8
}

fn mm_s(x: f64) -> i16 {
    (x * 1000.0).round().clamp(-32767.0, 32767.0) as i16
}

/// The instrument's true heading, its magnetic heading, the compass's
/// reading of it (degrees), and the recorded attitude (centidegrees, with
/// the compass's and tilt sensors' noise).
#[allow(clippy::type_complexity)]
fn headings(
    inst: &Instrument,
    ctx: &PingContext<'_>,
    rng: &mut ChaCha8Rng,
    s: &PackageState,
) -> Result<(f64, f64, f64, (u16, i16, i16)), SimError> {
    let cast = ctx.cast;
    let n = |rng: &mut ChaCha8Rng, sd: f64| if ctx.noise { sd * gauss(rng) } else { 0.0 };
    // The instrument's own true heading: the package's plus its mounting.
    // Tilts are the package's (a rotated mounting would mix pitch and roll;
    // a few degrees of tilt leave that a second-order effect on the beams).
    let heading_deg = (s.heading_deg + inst.mount_deg).rem_euclid(360.0);
    let magnetic = (heading_deg - ctx.declination_deg).rem_euclid(360.0);
    let measured = ctx
        .compass
        .measured_heading_deg(&CompassAttitude {
            heading_deg: magnetic,
            pitch_deg: s.pitch_deg,
            roll_deg: s.roll_deg,
        })
        .map_err(|source| SimError::Compass {
            context: format!("cast {}: compass", cast.id),
            source,
        })?;
    let measured = measured + inst.compass_bias_deg;
    // Compass precision about 0.5 degree, tilt 0.1 degree (TRDI specification).
    let heading_cdeg = ((measured + n(rng, 0.3)).rem_euclid(360.0) * 100.0).round() as u16 % 36000;
    let pitch_cdeg = ((s.pitch_deg + n(rng, 0.1)) * 100.0).round() as i16;
    let roll_cdeg = ((s.roll_deg + n(rng, 0.1)) * 100.0).round() as i16;
    Ok((
        heading_deg,
        magnetic,
        measured,
        (heading_cdeg, pitch_cdeg, roll_cdeg),
    ))
}

/// The bottom track of a ping: within range of the bottom, the
/// down-looker measures the bottom's velocity relative to itself along each
/// beam (`boundary_beams`, m/s, written by `to_frame`), and the vertical
/// range to where each beam (`dirs`, earth) meets the bottom `boundary_m`
/// below, both scaled by the sound speeds' ratio `scale` (`c_instrument /
/// c_water`); else no bottom.
fn bottom_track(
    inst: &Instrument,
    (boundary_m, scale): (f64, f64),
    dirs: &[[f64; 3]; 4],
    boundary_beams: [f64; 4],
    rng: &mut ChaCha8Rng,
    noise: bool,
    to_frame: impl Fn([f64; 4]) -> [i16; 4],
) -> BottomTrack {
    let n = |rng: &mut ChaCha8Rng, sd: f64| if noise { sd * gauss(rng) } else { 0.0 };
    let cos_b = BEAM_ANGLE_DEG.to_radians().cos();
    // Bottom track: within range of the bottom, the down-looker measures
    // the bottom's velocity relative to itself along each beam, and the
    // vertical range to where each beam meets the bottom.
    let mut bt = BottomTrack {
        pings_per_ensemble: 1,
        corr_min: 220,
        eval_amp_min: 30,
        mode: 5,
        error_velocity_max_mm_s: 1000,
        ref_layer_dm: [20, 80, 160],
        ref_velocity_mm_s: [BAD_VELOCITY; 4],
        velocity_mm_s: [BAD_VELOCITY; 4],
        max_depth_dm: Some(if inst.up { 2000 } else { 5500 }),
        rssi: Some([0; 4]),
        gain: Some(0),
        range_msb: Some([0; 4]),
        extra: vec![0; 6],
        ..BottomTrack::default()
    };
    if !inst.up && boundary_m < BOTTOM_TRACK_RANGE_M && boundary_m > 2.0 {
        let mut beams = [0.0; 4];
        for b in 0..4 {
            let slant = boundary_m / -dirs[b][2];
            let range_cm = (scale * slant * cos_b * 100.0 + n(rng, 20.0))
                .round()
                .max(1.0);
            bt.range_lsb_cm[b] = range_cm.min(65535.0) as u16;
            beams[b] = scale * boundary_beams[b] + n(rng, 0.01);
            bt.correlation[b] = 255;
            bt.eval_amp[b] = clamp_u8(52.0 + n(rng, 3.0));
            bt.percent_good[b] = 100;
        }
        bt.velocity_mm_s = to_frame(beams);
        bt.rssi = Some(bt.eval_amp);
    }
    bt
}

/// The variable leader of ping `number` at `t_s` (seconds from the cast's
/// start): the instrument clock (`clock_offset_s` fast), the measured
/// attitude (centidegrees), the temperature and pressure at the package.
fn variable_leader(
    cast: &CastSpec,
    s: &PackageState,
    (t_s, clock_offset_s, number): (f64, f64, u32),
    (pressure_dbar, sound_speed_m_s): (f64, u16),
    (heading_cdeg, pitch_cdeg, roll_cdeg): (u16, i16, i16),
) -> VariableLeader {
    // The instrument clock, in hundredths of a second.
    let centis = ((cast.start.0 + t_s + clock_offset_s) * 100.0).round() as i64;
    let (year, month, day) = ladcp_units::civil_from_days(centis.div_euclid(8_640_000));
    let rem = centis.rem_euclid(8_640_000);
    let clock = [
        year.rem_euclid(100) as u8,
        month as u8,
        day as u8,
        (rem / 360_000) as u8,
        (rem / 6000 % 60) as u8,
        (rem / 100 % 60) as u8,
        (rem % 100) as u8,
    ];
    VariableLeader {
        number_lsb: (number & 0xFFFF) as u16,
        rtc: clock,
        number_msb: (number >> 16) as u8,
        bit_result: 0,
        sound_speed_m_s,
        depth_dm: 0,
        heading_cdeg,
        pitch_cdeg,
        roll_cdeg,
        salinity_ppt: 35,
        temperature_cdeg_c: (cast.temperature_deg_c(s.depth_m) * 100.0).round() as i16,
        min_preping_wait: [0, 0, 0],
        heading_std_deg: 0,
        pitch_std_ddeg: 0,
        roll_std_ddeg: 0,
        adc: [60, 182, 100, 78, 69, 78, 130, 160],
        error_status: Some(0),
        reserved_46: Some(0),
        pressure_da_pa: Some(((pressure_dbar * 1000.0).round() as i32).cast_unsigned()),
        pressure_variance_da_pa: Some(0),
        spare_56: Some(0),
        rtc_y2k: Some([
            (year / 100) as u8,
            clock[0],
            clock[1],
            clock[2],
            clock[3],
            clock[4],
            clock[5],
            clock[6],
        ]),
        ..VariableLeader::default()
    }
}

/// The package's pressure and the sound speeds of a ping.
struct Acoustics {
    pressure_dbar: f64,
    /// The sound speed the instrument uses (and records), whole m/s.
    c_instrument: u16,
    /// The water's sound speed at the package, m/s.
    c_water_m_s: f64,
    /// `c_instrument / c_water`.
    scale: f64,
}

/// The instrument turns echo times into distances and Doppler shifts into
/// velocities with its own sound speed: both come out scaled by
/// `c_instrument / c_water` (the water's at the transducer; along the beam
/// it changes by under 1 % over a profiling range).
fn acoustics(inst: &Instrument, cast: &CastSpec, s: &PackageState) -> Result<Acoustics, SimError> {
    let pressure_dbar = gsw::conversions::p_from_z(-s.depth_m, cast.lat_deg, None, None)
        .map_err(|e| SimError::Parameter(format!("cast {}: pressure: {e:?}", cast.id)))?;
    let temperature_deg_c = cast.temperature_deg_c(s.depth_m);
    let c_water = sound_speed_m_s(
        cast.salinity_psu(s.depth_m),
        temperature_deg_c,
        pressure_dbar,
    )?;
    let c_instrument = match inst.sound_speed_m_s {
        Some(c) => c,
        None => sound_speed_m_s(35.0, temperature_deg_c, 0.0)?,
    }
    .round() as u16;
    Ok(Acoustics {
        pressure_dbar,
        c_instrument,
        c_water_m_s: c_water,
        scale: f64::from(c_instrument) / c_water,
    })
}

/// Sound speed, m/s, of water of practical salinity `sp` at in-situ
/// temperature `t_deg_c` and sea pressure `p_dbar` (TEOS-10 from the
/// potential temperature; reference salinity for absolute salinity).
fn sound_speed_m_s(sp: f64, t_deg_c: f64, p_dbar: f64) -> Result<f64, SimError> {
    let sa = gsw::conversions::sr_from_sp(sp);
    let pt = ladcp_units::seawater::potential_temperature_deg_c(sp, t_deg_c, p_dbar, 0.0);
    gsw::conversions::ct_from_pt(sa, pt)
        .and_then(|ct| gsw::volume::sound_speed(sa, ct, p_dbar))
        .map_err(|e| SimError::Parameter(format!("sound speed: {e:?}")))
}

/// Beam velocities as the PD0 file stores them: in beam coordinates, or
/// turned to earth by the instrument with its measured attitude.
struct Framer {
    frame: Frame,
    geometry: BeamGeometry,
    measured: Rotation,
}

impl Framer {
    fn new(inst: &Instrument, frame: Frame, (h, p, r): (u16, i16, i16)) -> Self {
        Framer {
            frame,
            geometry: inst.geometry(),
            measured: Rotation::from_attitude(&Attitude {
                heading_deg: f64::from(h) / 100.0,
                pitch_deg: f64::from(p) / 100.0,
                roll_deg: f64::from(r) / 100.0,
                up: inst.up,
            }),
        }
    }

    /// Four beam velocities (m/s) as stored, mm/s; all bad if one is.
    fn to_frame(&self, b: [f64; 4]) -> [i16; 4] {
        if b.iter().any(|x| !x.is_finite()) {
            return [BAD_VELOCITY; 4];
        }
        match self.frame {
            Frame::Beam => b.map(mm_s),
            Frame::Earth => {
                let i = self.geometry.beam_to_instrument(b);
                let e = self.measured.instrument_to_earth([i[0], i[1], i[2]]);
                [e[0], e[1], e[2], i[3]].map(mm_s)
            }
        }
    }
}

/// Simulate one ping of `inst` at true time `t_s` (s since the cast start).
pub(crate) fn ping(
    inst: &Instrument,
    ctx: &PingContext<'_>,
    rng: &mut ChaCha8Rng,
    t_s: f64,
    clock_offset_s: f64,
    number: u32,
) -> Result<(Ensemble, PingTruth), SimError> {
    let cast = ctx.cast;
    let s = cast.motion.package(t_s);
    let n = |rng: &mut ChaCha8Rng, sd: f64| if ctx.noise { sd * gauss(rng) } else { 0.0 };
    let (heading_deg, magnetic, measured, (heading_cdeg, pitch_cdeg, roll_cdeg)) =
        headings(inst, ctx, rng, &s)?;
    let acoustic = acoustics(inst, cast, &s)?;
    let scale = acoustic.scale;

    let true_rot = Rotation::from_attitude(&Attitude {
        heading_deg,
        pitch_deg: s.pitch_deg,
        roll_deg: s.roll_deg,
        up: inst.up,
    });
    let geometry = inst.geometry();
    let dirs = inst
        .beam_directions()
        .map(|d| true_rot.instrument_to_earth(d));
    let pkg = s.velocity_m_s;
    let relative = |depth_m: f64| {
        let [u, v] = cast.ocean.velocity(depth_m.max(0.0));
        [u - pkg[0], v - pkg[1], -pkg[2]]
    };
    let beam_of = |v: [f64; 3]| {
        let i = true_rot.earth_to_instrument(v);
        geometry.instrument_to_beam([i[0], i[1], i[2], 0.0])
    };
    // Distance from the transducer to the boundary it looks at.
    let boundary_m = if inst.up {
        s.depth_m
    } else {
        cast.bottom_depth_m - s.depth_m
    };
    let boundary_rel = if inst.up {
        relative(0.0)
    } else {
        [-pkg[0], -pkg[1], -pkg[2]]
    };
    let boundary_beams = beam_of(boundary_rel);
    let range_m = inst.range_surface_m
        * (inst.range_deep_fraction
            + (1.0 - inst.range_deep_fraction) * (-s.depth_m / 1000.0).exp())
        * (1.0 + n(rng, 0.05));
    let cos_b = BEAM_ANGLE_DEG.to_radians().cos();
    // The previous ping's boundary echo, as true distances along the axis:
    // from its side lobe (straight at the boundary) to each beam's.
    let back_m = 0.5 * acoustic.c_water_m_s * ctx.ping_interval_s;
    let previous_ping = (inst.previous_ping_echo_counts > 0.0).then(|| {
        let along = |b: usize| (boundary_m / dirs[b][2].abs() - back_m) * cos_b;
        ((boundary_m - back_m) * cos_b, [0, 1, 2, 3].map(along))
    });
    let nc = usize::from(inst.n_cells);
    let mut beam_m_s = vec![[f64::NAN; 4]; nc];
    let mut corr = Vec::with_capacity(nc * 4);
    let mut echo = Vec::with_capacity(nc * 4);
    for (k, cell) in beam_m_s.iter_mut().enumerate() {
        // The true distance of the cell the instrument calls `cell_distance_m`.
        let (d, cell_m) = (inst.cell_distance_m(k) / scale, inst.cell_m / scale);
        let slant = d / cos_b;
        let near_edge = d - 0.5 * cell_m;
        let far_edge = d + 0.5 * cell_m;
        for b in 0..4 {
            let depth = s.depth_m - slant * dirs[b][2];
            let water = beam_of(relative(depth))[b];
            let base_echo = inst.echo_floor
                + (inst.echo_near - inst.echo_floor) * (-d / inst.echo_decay_m).exp();
            let (c, e, v) = if near_edge >= boundary_m {
                // Beyond the bottom or the surface: no water.
                (15.0, inst.echo_floor + 10.0, f64::NAN)
            } else if far_edge > boundary_m * cos_b
                || previous_ping.is_some_and(|(lo, hi)| far_edge > lo && near_edge < hi[b])
            {
                // Side-lobe contamination or the previous ping's: the
                // boundary echo, strong and moving with the boundary,
                // swamps the water's.
                let extra = if far_edge > boundary_m * cos_b {
                    60.0
                } else {
                    inst.previous_ping_echo_counts
                };
                (
                    110.0,
                    base_echo + extra,
                    scale * (0.3 * water + 0.7 * boundary_beams[b]),
                )
            } else {
                let c = 12.0 + 116.0 / (1.0 + ((d - range_m) / (0.7 * cell_m)).exp());
                (c, base_echo, scale * water)
            };
            let c = (c + n(rng, 3.0)).clamp(0.0, 255.0);
            corr.push(clamp_u8(c));
            echo.push(clamp_u8(e + n(rng, 2.0)));
            if c >= LOW_CORRELATION && v.is_finite() {
                // Noise grows as the correlation falls towards the threshold.
                cell[b] = v + n(rng, inst.noise_m_s * 116.0 / (c - 12.0).max(30.0));
            }
        }
    }

    let framer = Framer::new(inst, ctx.frame, (heading_cdeg, pitch_cdeg, roll_cdeg));
    let to_frame = |b: [f64; 4]| framer.to_frame(b);
    let mut velocity = Vec::with_capacity(nc * 4);
    let mut good = Vec::with_capacity(nc * 4);
    for cell in &beam_m_s {
        let v = to_frame(*cell);
        velocity.extend(v);
        good.extend(v.map(|x| if x == BAD_VELOCITY { 0u8 } else { 100 }));
    }

    let bt = bottom_track(
        inst,
        (boundary_m, scale),
        &dirs,
        boundary_beams,
        rng,
        ctx.noise,
        to_frame,
    );

    let variable = variable_leader(
        cast,
        &s,
        (t_s, clock_offset_s, number),
        (acoustic.pressure_dbar, acoustic.c_instrument),
        (heading_cdeg, pitch_cdeg, roll_cdeg),
    );
    let cells = |d: Vec<u8>| CellBeam::new(nc, 4, d);
    let mut e = Ensemble::new(
        inst.fixed_leader(ctx.frame),
        variable,
        CellBeam::new(nc, 4, velocity),
        cells(corr),
        cells(echo),
        cells(good),
    );
    e.bottom_track = Some(bt);
    let truth = PingTruth {
        time: cast.start + t_s,
        state: s,
        declination_deg: ctx.declination_deg,
        magnetic_heading_deg: magnetic,
        measured_heading_deg: measured,
    };
    Ok((e, truth))
}
