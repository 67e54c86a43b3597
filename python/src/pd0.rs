//! A decoded PD0 file as flat, C-ordered arrays (time x cell x beam), ready
//! to become numpy arrays without a copy. No Python here: `lib.rs` hands
//! these vectors over.

use ladcp_rdi::{CellBeam, Decoded, Ensemble, FixedLeader};

/// One per-ensemble (time) series, named with its unit.
pub struct Series {
    pub name: &'static str,
    pub values: Vec<f64>,
}

/// One time x cell x beam array (or time x beam for bottom track).
pub struct Grid {
    pub name: &'static str,
    pub values: Vec<f64>,
}

/// The arrays of a file.
pub struct Pd0Arrays {
    pub n_time: usize,
    pub n_cell: usize,
    pub n_beam: usize,
    /// Seconds since 1970 (UTC), `NaN` where the clock is invalid.
    pub time_s: Vec<f64>,
    /// Byte offset of each ensemble.
    pub offset: Vec<u64>,
    /// Ensemble numbers.
    pub number: Vec<u32>,
    /// Up-looking per ensemble.
    pub up_looking: Vec<bool>,
    /// Per-ensemble scalars (`NaN` where absent).
    pub series: Vec<Series>,
    /// time x cell x beam arrays (`NaN` where bad, absent or padding).
    pub profiles: Vec<Grid>,
    /// time x beam bottom-track arrays (empty when no ensemble has bottom track).
    pub bottom_track: Vec<Grid>,
    /// The frame of the velocities of the first ensemble.
    pub coordinate_system: &'static str,
    /// Fixed-leader fields that change within the file.
    pub config_varies: Vec<&'static str>,
}

fn profile<T: Copy>(
    out: &mut [f64],
    n_cell: usize,
    n_beam: usize,
    t: usize,
    a: &CellBeam<T>,
    value: impl Fn(T) -> f64,
) {
    let base = t * n_cell * n_beam;
    for c in 0..a.n_cells.min(n_cell) {
        let row = a.cell(c);
        let dst = &mut out[base + c * n_beam..base + c * n_beam + n_beam];
        for (d, &x) in dst.iter_mut().zip(row) {
            *d = value(x);
        }
    }
}

fn velocity(x: i16) -> f64 {
    if x == ladcp_rdi::BAD_VELOCITY {
        f64::NAN
    } else {
        f64::from(x) / 1000.0
    }
}

/// Which fixed-leader fields differ from the first ensemble's somewhere.
fn varies(ensembles: &[Ensemble]) -> Vec<&'static str> {
    let Some(first) = ensembles.first() else {
        return Vec::new();
    };
    type Key = fn(&FixedLeader) -> u64;
    let keys: [(&'static str, Key); 8] = [
        ("n_cells", |f| f.n_cells.into()),
        ("n_beams", |f| f.n_beams.into()),
        ("cell_size", |f| f.cell_size_cm.into()),
        ("bin1_distance", |f| f.bin1_distance_cm.into()),
        ("blank", |f| f.blank_cm.into()),
        ("orientation", |f| u64::from(f.is_up_looking())),
        ("coordinate_system", |f| {
            u64::from((f.coord_transform >> 3) & 3)
        }),
        ("pings_per_ensemble", |f| f.pings_per_ensemble.into()),
    ];
    keys.iter()
        .filter(|(_, k)| ensembles.iter().any(|e| k(&e.fixed) != k(&first.fixed)))
        .map(|(name, _)| *name)
        .collect()
}

/// The arrays of `decoded` (cells and beams padded to the most any ensemble has).
pub fn arrays(decoded: &Decoded) -> Pd0Arrays {
    let ens = &decoded.ensembles;
    let n_time = ens.len();
    let n_cell = ens
        .iter()
        .map(|e| usize::from(e.fixed.n_cells))
        .max()
        .unwrap_or(0);
    let n_beam = ens
        .iter()
        .map(|e| usize::from(e.fixed.n_beams))
        .max()
        .unwrap_or(0);
    let n = n_time * n_cell * n_beam;
    let mut vel = vec![f64::NAN; n];
    let mut corr = vec![f64::NAN; n];
    let mut echo = vec![f64::NAN; n];
    let mut pg = vec![f64::NAN; n];
    let any_bt = ens.iter().any(|e| e.bottom_track.is_some());
    let nb = if any_bt { n_time * n_beam } else { 0 };
    let mut bt: [Vec<f64>; 5] = std::array::from_fn(|_| vec![f64::NAN; nb]);
    let scalar_names: [&'static str; 14] = [
        "heading_deg",
        "pitch_deg",
        "roll_deg",
        "temperature_deg_c",
        "pressure_dbar",
        "transducer_depth_m",
        "sound_speed_m_s",
        "salinity_psu",
        "heading_std_deg",
        "pitch_std_deg",
        "roll_std_deg",
        "n_cells",
        "cell_size_m",
        "bin1_distance_m",
    ];
    let mut scalars: Vec<Vec<f64>> = vec![Vec::with_capacity(n_time); scalar_names.len()];
    let float = |x: u8| f64::from(x);
    for (t, e) in ens.iter().enumerate() {
        let v = &e.variable;
        let row = [
            v.heading_deg(),
            v.pitch_deg(),
            v.roll_deg(),
            v.temperature_deg_c(),
            v.pressure_dbar().unwrap_or(f64::NAN),
            v.depth_m(),
            v.sound_speed_m_s(),
            v.salinity_psu(),
            f64::from(v.heading_std_deg),
            f64::from(v.pitch_std_ddeg) / 10.0,
            f64::from(v.roll_std_ddeg) / 10.0,
            f64::from(e.fixed.n_cells),
            e.cell_size_m(),
            e.bin1_distance_m(),
        ];
        for (s, x) in scalars.iter_mut().zip(row) {
            s.push(x);
        }
        if let Some(a) = &e.velocity {
            profile(&mut vel, n_cell, n_beam, t, a, velocity);
        }
        if let Some(a) = &e.correlation {
            profile(&mut corr, n_cell, n_beam, t, a, float);
        }
        if let Some(a) = &e.echo {
            profile(&mut echo, n_cell, n_beam, t, a, float);
        }
        if let Some(a) = &e.percent_good {
            profile(&mut pg, n_cell, n_beam, t, a, float);
        }
        if let Some(b) = &e.bottom_track {
            let range = b.range_m();
            for beam in 0..n_beam.min(4) {
                let at = t * n_beam + beam;
                bt[0][at] = range[beam].unwrap_or(f64::NAN);
                bt[1][at] = velocity(b.velocity_mm_s[beam]);
                bt[2][at] = f64::from(b.correlation[beam]);
                bt[3][at] = f64::from(b.eval_amp[beam]);
                bt[4][at] = f64::from(b.percent_good[beam]);
            }
        }
    }
    let [bt_range, bt_vel, bt_corr, bt_amp, bt_pg] = bt;
    let bottom_track = if any_bt {
        vec![
            Grid {
                name: "bt_range",
                values: bt_range,
            },
            Grid {
                name: "bt_velocity",
                values: bt_vel,
            },
            Grid {
                name: "bt_correlation",
                values: bt_corr,
            },
            Grid {
                name: "bt_eval_amp",
                values: bt_amp,
            },
            Grid {
                name: "bt_percent_good",
                values: bt_pg,
            },
        ]
    } else {
        Vec::new()
    };
    Pd0Arrays {
        n_time,
        n_cell,
        n_beam,
        time_s: ens
            .iter()
            .map(|e| e.unix_seconds().unwrap_or(f64::NAN))
            .collect(),
        offset: ens.iter().map(|e| e.offset).collect(),
        number: ens.iter().map(Ensemble::number).collect(),
        up_looking: ens.iter().map(Ensemble::is_up_looking).collect(),
        series: scalar_names
            .iter()
            .zip(scalars)
            .map(|(&name, values)| Series { name, values })
            .collect(),
        profiles: vec![
            Grid {
                name: "velocity",
                values: vel,
            },
            Grid {
                name: "correlation",
                values: corr,
            },
            Grid {
                name: "echo",
                values: echo,
            },
            Grid {
                name: "percent_good",
                values: pg,
            },
        ],
        bottom_track,
        coordinate_system: ens.first().map_or("beam", |e| e.coordinate_system().name()),
        config_varies: varies(ens),
    }
}
