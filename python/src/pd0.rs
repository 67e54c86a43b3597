//! A PD0 file as flat, C-ordered arrays (time x cell x beam), ready to
//! become numpy arrays without a copy. No Python here: `lib.rs` hands these
//! vectors over.
//!
//! Ensembles are put into the arrays as the streaming decoder yields them
//! and then dropped, so the decoded file is never held twice. Cells and
//! beams are padded to the most any ensemble has (`NaN`); profile arrays
//! are `f32`, which holds every stored integer and its scaled value to far
//! better than the stored resolution (1 mm/s, 1 count).

use std::path::Path;

use ladcp_rdi::{CellBeam, DefectCounts, Diagnostic, Ensemble, FileError, FixedLeader};

/// Bottom-track beams (the PD0 bottom-track block always has 4).
pub const BT_BEAMS: usize = 4;

/// Per-ensemble scalars, in this order, named with their unit.
pub const SERIES: [&str; 14] = [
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

/// time x cell x beam arrays, in this order.
pub const PROFILES: [&str; 4] = ["velocity", "correlation", "echo", "percent_good"];

/// time x 4 bottom-track arrays, in this order.
pub const BOTTOM_TRACK: [&str; 5] = [
    "bt_range",
    "bt_velocity",
    "bt_correlation",
    "bt_eval_amp",
    "bt_percent_good",
];

type Key = fn(&FixedLeader) -> u64;
const VARY: [(&str, Key); 8] = [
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
    /// [`SERIES`], each one value per ensemble (`NaN` where absent).
    pub series: Vec<Vec<f64>>,
    /// [`PROFILES`], time x cell x beam (`NaN` where bad, absent or padding).
    pub profiles: Vec<Vec<f32>>,
    /// [`BOTTOM_TRACK`], time x 4 (empty when no ensemble has bottom track).
    pub bottom_track: Vec<Vec<f32>>,
    /// The first ensemble's fixed leader.
    pub first: Option<FixedLeader>,
    /// Fixed-leader fields that change within the file.
    pub config_varies: Vec<&'static str>,
    /// Diagnostics, in input order.
    pub diagnostics: Vec<Diagnostic>,
    /// Diagnostics counted per kind.
    pub counts: DefectCounts,
    /// Bytes read.
    pub bytes: u64,
}

fn velocity(x: i16) -> f32 {
    if x == ladcp_rdi::BAD_VELOCITY {
        f32::NAN
    } else {
        f32::from(x) / 1000.0
    }
}

/// Copy `a` into time row `t` of a grid with `n_cell` x `n_beam` per row.
fn put<T: Copy>(
    grid: &mut [f32],
    n_cell: usize,
    n_beam: usize,
    t: usize,
    a: &CellBeam<T>,
    value: impl Fn(T) -> f32,
) {
    let row = &mut grid[t * n_cell * n_beam..(t + 1) * n_cell * n_beam];
    if a.n_beams == n_beam && a.n_cells <= n_cell {
        for (d, &x) in row.iter_mut().zip(&a.data) {
            *d = value(x);
        }
    } else {
        for c in 0..a.n_cells.min(n_cell) {
            for (d, &x) in row[c * n_beam..(c + 1) * n_beam].iter_mut().zip(a.cell(c)) {
                *d = value(x);
            }
        }
    }
}

/// A grid of `rows` rows re-laid from `old` cells x beams to `new` ones.
fn relayout(grid: &[f32], rows: usize, old: (usize, usize), new: (usize, usize)) -> Vec<f32> {
    let mut out = vec![f32::NAN; rows * new.0 * new.1];
    for t in 0..rows {
        for c in 0..old.0 {
            let src = &grid[(t * old.0 + c) * old.1..(t * old.0 + c + 1) * old.1];
            let at = (t * new.0 + c) * new.1;
            out[at..at + old.1].copy_from_slice(src);
        }
    }
    out
}

impl Pd0Arrays {
    fn new() -> Self {
        Pd0Arrays {
            n_time: 0,
            n_cell: 0,
            n_beam: 0,
            time_s: Vec::new(),
            offset: Vec::new(),
            number: Vec::new(),
            up_looking: Vec::new(),
            series: vec![Vec::new(); SERIES.len()],
            profiles: vec![Vec::new(); PROFILES.len()],
            bottom_track: Vec::new(),
            first: None,
            config_varies: Vec::new(),
            diagnostics: Vec::new(),
            counts: DefectCounts::default(),
            bytes: 0,
        }
    }

    fn push(&mut self, e: &Ensemble) {
        let (nc, nb) = (usize::from(e.fixed.n_cells), usize::from(e.fixed.n_beams));
        if nc > self.n_cell || nb > self.n_beam {
            let new = (nc.max(self.n_cell), nb.max(self.n_beam));
            for g in &mut self.profiles {
                *g = relayout(g, self.n_time, (self.n_cell, self.n_beam), new);
            }
            (self.n_cell, self.n_beam) = new;
        }
        let t = self.n_time;
        self.n_time += 1;
        let per = self.n_cell * self.n_beam;
        for g in &mut self.profiles {
            g.resize(self.n_time * per, f32::NAN);
        }
        let (n_cell, n_beam) = (self.n_cell, self.n_beam);
        let count = |x: u8| f32::from(x);
        let [vel, corr, echo, pg] = &mut self.profiles[..] else {
            unreachable!("four profile arrays")
        };
        if let Some(a) = &e.velocity {
            put(vel, n_cell, n_beam, t, a, velocity);
        }
        if let Some(a) = &e.correlation {
            put(corr, n_cell, n_beam, t, a, count);
        }
        if let Some(a) = &e.echo {
            put(echo, n_cell, n_beam, t, a, count);
        }
        if let Some(a) = &e.percent_good {
            put(pg, n_cell, n_beam, t, a, count);
        }
        if let Some(b) = &e.bottom_track {
            if self.bottom_track.is_empty() {
                self.bottom_track = vec![vec![f32::NAN; t * BT_BEAMS]; BOTTOM_TRACK.len()];
            }
            let range = b.range_cm();
            let rows: [[f32; BT_BEAMS]; 5] = [
                range.map(|r| if r == 0 { f32::NAN } else { r as f32 / 100.0 }),
                b.velocity_mm_s.map(velocity),
                b.correlation.map(count),
                b.eval_amp.map(count),
                b.percent_good.map(count),
            ];
            for (g, row) in self.bottom_track.iter_mut().zip(rows) {
                g.extend_from_slice(&row);
            }
        } else if !self.bottom_track.is_empty() {
            for g in &mut self.bottom_track {
                g.extend_from_slice(&[f32::NAN; BT_BEAMS]);
            }
        }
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
        for (s, x) in self.series.iter_mut().zip(row) {
            s.push(x);
        }
        self.time_s.push(e.unix_seconds().unwrap_or(f64::NAN));
        self.offset.push(e.offset);
        self.number.push(e.number());
        self.up_looking.push(e.is_up_looking());
        match &self.first {
            None => self.first = Some(e.fixed.clone()),
            Some(first) => {
                for (name, key) in VARY {
                    if key(&e.fixed) != key(first) && !self.config_varies.contains(&name) {
                        self.config_varies.push(name);
                    }
                }
            }
        }
    }
}

/// Decode the file at `path` into arrays, ensemble by ensemble.
pub fn read(path: &Path) -> Result<Pd0Arrays, FileError> {
    let file = std::fs::File::open(path).map_err(|source| FileError {
        path: path.to_path_buf(),
        source,
    })?;
    let mut out = Pd0Arrays::new();
    let mut decoder = ladcp_rdi::Decoder::new(file);
    for item in decoder.by_ref() {
        match item {
            Ok(e) => out.push(&e),
            Err(d) => {
                out.counts.add(&d.kind);
                out.diagnostics.push(d);
            }
        }
    }
    out.bytes = decoder.bytes_read();
    Ok(out)
}
