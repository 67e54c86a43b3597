//! `ladcp pd0 inspect|dump`: look inside PD0 files.

use std::fmt::Write as _;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::{Args, Subcommand};
use ladcp_rdi::{CellBeam, Ensemble};
use ladcp_units::UtcTime;

/// `ladcp pd0`.
#[derive(Debug, Args)]
pub struct Pd0Args {
    #[command(subcommand)]
    /// What to do with the files.
    pub action: Pd0Action,
}

/// The `pd0` actions.
#[derive(Debug, Subcommand)]
pub enum Pd0Action {
    /// Summarise PD0 files: instrument, configuration, ensembles, time span, defects.
    Inspect {
        /// PD0 files.
        #[arg(required = true)]
        files: Vec<PathBuf>,
    },
    /// Write one JSON object per ensemble (JSON Lines) to standard output.
    Dump {
        /// A PD0 file.
        file: PathBuf,
    },
}

fn open(path: &Path) -> anyhow::Result<ladcp_rdi::Decoder<std::fs::File>> {
    if let Some(why) = crate::config::input_file_problem(path) {
        anyhow::bail!("{why}");
    }
    let file =
        std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    Ok(ladcp_rdi::Decoder::new(file))
}

/// Run `ladcp pd0`. Files are streamed: memory does not grow with their
/// length. A file without a single ensemble is an error (after the others
/// have been inspected).
pub fn run(args: &Pd0Args) -> anyhow::Result<()> {
    match &args.action {
        Pd0Action::Inspect { files } => {
            let stdout = std::io::stdout();
            let mut out = BufWriter::new(stdout.lock());
            let mut empty = Vec::new();
            for (k, path) in files.iter().enumerate() {
                let mut summary = Summary::default();
                let mut decoder = open(path)?;
                for item in decoder.by_ref() {
                    summary.push(item);
                }
                summary.bytes = decoder.bytes_read();
                if k > 0 {
                    writeln!(out)?;
                }
                out.write_all(summary.render(path).as_bytes())?;
                if summary.n == 0 {
                    empty.push(path.display().to_string());
                }
            }
            out.flush()?;
            anyhow::ensure!(
                empty.is_empty(),
                "no PD0 ensemble found in {}",
                empty.join(", ")
            );
            Ok(())
        }
        Pd0Action::Dump { file } => {
            let stdout = std::io::stdout();
            let mut out = BufWriter::with_capacity(1 << 16, stdout.lock());
            let mut line = String::with_capacity(8192);
            let mut index = 0;
            for item in open(file)? {
                match item {
                    Ok(e) => {
                        line.clear();
                        dump_line(&mut line, index, &e);
                        index += 1;
                        out.write_all(line.as_bytes())
                            .with_context(|| "writing to standard output")?;
                    }
                    Err(d) => eprintln!("{}: {d}", file.display()),
                }
            }
            out.flush()?;
            anyhow::ensure!(index > 0, "{}: no PD0 ensemble found", file.display());
            Ok(())
        }
    }
}

/// Instrument family from the firmware version byte (dolfyn/mhkit table).
fn family(fw: u8) -> &'static str {
    match fw {
        4 | 5 => "BroadBand",
        6 | 9 | 19 | 37 | 53 => "Navigator",
        8 | 16 | 43 | 50 | 51 | 52 | 77 | 78 => "Workhorse",
        10 => "Rio Grande",
        11 => "H-ADCP",
        14 | 23 => "Ocean Surveyor",
        28 => "ChannelMaster",
        31 => "StreamPro",
        34 => "Explorer",
        41 | 55 => "DVS",
        44 => "RiverRay",
        47 | 66 => "Sentinel V",
        56 => "RiverPro",
        59 => "Meridian",
        61 => "Pinnacle",
        67 => "Pathfinder",
        73 => "Pioneer",
        74 => "Tasman",
        76 => "WayFinder",
        _ => "unknown RDI instrument",
    }
}

fn iso(t: Option<f64>) -> String {
    t.map_or_else(
        || "invalid clock".to_owned(),
        |s| UtcTime(s).to_iso8601_millis(),
    )
}

fn fmt_range(r: Option<(f64, f64)>, unit: &str) -> String {
    match r {
        None => "none".to_owned(),
        Some((lo, hi)) if lo == hi => format!("{lo} {unit}").trim_end().to_owned(),
        Some((lo, hi)) => format!("{lo} .. {hi} {unit}").trim_end().to_owned(),
    }
}

/// Running range of a quantity (non-finite values skipped).
#[derive(Clone, Copy, Default)]
struct Range(Option<(f64, f64)>);

impl Range {
    fn add(&mut self, v: f64) {
        if v.is_finite() {
            self.0 = Some(self.0.map_or((v, v), |(lo, hi)| (lo.min(v), hi.max(v))));
        }
    }
}

/// What `pd0 inspect` prints, gathered one ensemble at a time.
#[derive(Default)]
struct Summary {
    first: Option<Ensemble>,
    last: Option<(u32, Option<f64>)>,
    n: usize,
    up: usize,
    bt: usize,
    cells: Range,
    cell_m: Range,
    bin1_m: Range,
    heading: Range,
    pitch: Range,
    roll: Range,
    temperature: Range,
    pressure: Range,
    sound_speed: Range,
    counts: ladcp_rdi::DefectCounts,
    defects: Vec<ladcp_rdi::Diagnostic>,
    bytes: u64,
}

/// Defects listed by `pd0 inspect` (the rest are counted).
const SHOWN: usize = 20;

impl Summary {
    fn push(&mut self, item: Result<Ensemble, ladcp_rdi::Diagnostic>) {
        let e = match item {
            Ok(e) => e,
            Err(d) => {
                self.counts.add(&d.kind);
                if d.kind.is_defect() && self.defects.len() < SHOWN {
                    self.defects.push(d);
                }
                return;
            }
        };
        self.n += 1;
        self.up += usize::from(e.is_up_looking());
        self.bt += usize::from(e.bottom_track.is_some());
        self.cells.add(f64::from(e.fixed.n_cells));
        self.cell_m.add(e.cell_size_m());
        self.bin1_m.add(e.bin1_distance_m());
        self.heading.add(e.heading_deg());
        self.pitch.add(e.pitch_deg());
        self.roll.add(e.roll_deg());
        self.temperature.add(e.temperature_deg_c());
        if let Some(p) = e.pressure_dbar() {
            self.pressure.add(p);
        }
        self.sound_speed.add(e.sound_speed_m_s());
        self.last = Some((e.number(), e.unix_seconds()));
        if self.first.is_none() {
            self.first = Some(e);
        }
    }

    fn render(&self, path: &Path) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "{}: {} bytes", path.display(), self.bytes);
        match &self.first {
            Some(first) => self.render_ensembles(&mut s, first),
            None => {
                let _ = writeln!(s, "  no ensembles");
            }
        }
        let c = &self.counts;
        let _ = writeln!(
            s,
            "  defects:      {} (junk {}, corrupt {}, truncated {}, invalid {}, bad blocks {}, read errors {}); {} other records skipped",
            c.defects(),
            c.junk,
            c.corrupt,
            c.truncated,
            c.invalid,
            c.bad_block,
            c.io,
            c.other_records
        );
        for x in &self.defects {
            let _ = writeln!(s, "    {x}");
        }
        if c.defects() > self.defects.len() {
            let _ = writeln!(s, "    ... and {} more", c.defects() - self.defects.len());
        }
        s
    }

    fn render_ensembles(&self, s: &mut String, first: &Ensemble) {
        let f = &first.fixed;
        let serial = f
            .serial_number
            .map_or_else(String::new, |n| format!(", serial {n}"));
        let _ = writeln!(
            s,
            "  instrument:   {} {} kHz, firmware {}.{:02}{serial}",
            family(f.fw_version),
            f.frequency_khz().map_or("?".to_owned(), |k| k.to_string()),
            f.fw_version,
            f.fw_revision
        );
        let orientation = match self.up {
            0 => "down-looking".to_owned(),
            n if n == self.n => "up-looking".to_owned(),
            n => format!("{} down / {n} up ensembles", self.n - n),
        };
        let _ = writeln!(
            s,
            "  head:         {} beams, {} degrees, {}, {orientation}",
            f.n_beams,
            f.beam_angle_deg().map_or("?".to_owned(), |a| a.to_string()),
            if f.is_convex() { "convex" } else { "concave" },
        );
        let _ = writeln!(
            s,
            "  profile:      {} cells of {}, bin 1 at {}, blank {} m, {} pings/ensemble, ping interval {} s",
            fmt_range(self.cells.0, ""),
            fmt_range(self.cell_m.0, "m"),
            fmt_range(self.bin1_m.0, "m"),
            f.blank_m(),
            f.pings_per_ensemble,
            f.ping_interval_s(),
        );
        let _ = writeln!(
            s,
            "  coordinates:  {} (tilts {}, 3-beam {}, bin mapping {})",
            f.coordinate_system().name(),
            f.tilts_used(),
            f.three_beam_allowed(),
            f.bin_mapping()
        );
        let (last_number, t1) = self.last.unwrap_or((first.number(), first.unix_seconds()));
        let t0 = first.unix_seconds();
        let span = match (t0, t1) {
            (Some(a), Some(b)) => format!(" ({:.1} s)", b - a),
            _ => String::new(),
        };
        let _ = writeln!(
            s,
            "  ensembles:    {} (numbers {} .. {}), {} .. {}{span}",
            self.n,
            first.number(),
            last_number,
            iso(t0),
            iso(t1)
        );
        let _ = writeln!(
            s,
            "  attitude:     heading {}, pitch {}, roll {}",
            fmt_range(self.heading.0, "deg"),
            fmt_range(self.pitch.0, "deg"),
            fmt_range(self.roll.0, "deg"),
        );
        let _ = writeln!(
            s,
            "  sensors:      temperature {}, pressure {}, sound speed {}",
            fmt_range(self.temperature.0, "degC"),
            fmt_range(self.pressure.0, "dbar"),
            fmt_range(self.sound_speed.0, "m/s"),
        );
        let _ = writeln!(s, "  bottom track: in {} of {} ensembles", self.bt, self.n);
    }
}

fn push_f64(s: &mut String, x: f64) {
    if x.is_finite() {
        let _ = write!(s, "{x}");
    } else {
        s.push_str("null");
    }
}

fn push_array<T: Copy>(
    s: &mut String,
    a: &Option<CellBeam<T>>,
    mut item: impl FnMut(&mut String, T),
) {
    let Some(a) = a else {
        s.push_str("null");
        return;
    };
    s.push('[');
    for c in 0..a.n_cells {
        if c > 0 {
            s.push(',');
        }
        s.push('[');
        for (b, &v) in a.cell(c).iter().enumerate() {
            if b > 0 {
                s.push(',');
            }
            item(s, v);
        }
        s.push(']');
    }
    s.push(']');
}

fn push_opt(s: &mut String, x: Option<f64>) {
    match x {
        Some(x) => push_f64(s, x),
        None => s.push_str("null"),
    }
}

/// One ensemble as a JSON object line (keys fixed by issue 3).
fn dump_line(s: &mut String, index: usize, e: &Ensemble) {
    let time = e.unix_seconds().map_or_else(
        || "null".to_owned(),
        |t| format!("\"{}\"", UtcTime(t).to_iso8601_millis()),
    );
    let _ = write!(
        s,
        "{{\"index\":{index},\"offset\":{},\"number\":{},\"time\":{time},\"coord\":\"{}\",\"up\":{},\"n_beams\":{},\"n_cells\":{},\"cell_m\":",
        e.offset,
        e.number(),
        e.coordinate_system().name(),
        e.is_up_looking(),
        e.fixed.n_beams,
        e.fixed.n_cells,
    );
    push_f64(s, e.cell_size_m());
    s.push_str(",\"bin1_m\":");
    push_f64(s, e.bin1_distance_m());
    s.push_str(",\"heading_deg\":");
    push_f64(s, e.heading_deg());
    s.push_str(",\"pitch_deg\":");
    push_f64(s, e.pitch_deg());
    s.push_str(",\"roll_deg\":");
    push_f64(s, e.roll_deg());
    s.push_str(",\"temperature_degC\":");
    push_f64(s, e.temperature_deg_c());
    s.push_str(",\"salinity_psu\":");
    push_f64(s, e.variable.salinity_psu());
    s.push_str(",\"pressure_dbar\":");
    push_opt(s, e.pressure_dbar());
    s.push_str(",\"sound_speed_m_s\":");
    push_f64(s, e.sound_speed_m_s());
    s.push_str(",\"velocity_m_s\":");
    push_array(s, &e.velocity, |s, v| {
        push_opt(
            s,
            (v != ladcp_rdi::BAD_VELOCITY).then(|| f64::from(v) / 1000.0),
        );
    });
    for (key, a) in [
        ("correlation", &e.correlation),
        ("echo", &e.echo),
        ("percent_good", &e.percent_good),
    ] {
        let _ = write!(s, ",\"{key}\":");
        push_array(s, a, |s, v| {
            let _ = write!(s, "{v}");
        });
    }
    s.push_str(",\"bt\":");
    match &e.bottom_track {
        None => s.push_str("null"),
        Some(bt) => {
            s.push_str("{\"range_m\":[");
            for (k, r) in bt.range_m().into_iter().enumerate() {
                if k > 0 {
                    s.push(',');
                }
                push_opt(s, r);
            }
            s.push_str("],\"velocity_m_s\":[");
            for (k, v) in bt.velocity_m_s().into_iter().enumerate() {
                if k > 0 {
                    s.push(',');
                }
                push_opt(s, v);
            }
            s.push_str("]}");
        }
    }
    s.push_str("}\n");
}
