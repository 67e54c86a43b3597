//! Finding, verifying and decoding PD0 records in a byte stream.

use std::collections::VecDeque;
use std::fmt;
use std::io::{self, Read};
use std::path::{Path, PathBuf};

use crate::ensemble::{
    BottomTrack, CellBeam, Ensemble, FixedLeader, SurfaceLayer, VariableLeader, VerticalBeam,
    VerticalRange,
};
use crate::ids;

/// Longest fixed or variable leader accepted (real ones are 42..=66 bytes);
/// longer "leaders" come from corrupt records whose checksum matches by chance.
const MAX_LEADER_LEN: usize = 128;

/// Why a record with a valid checksum is not a readable ensemble.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum InvalidReason {
    /// The data-type offsets are not increasing inside the record.
    BadOffsets,
    /// No fixed leader (0x0000/0x0001).
    NoFixedLeader,
    /// No variable leader (0x0080/0x0081).
    NoVariableLeader,
    /// Fixed leader shorter than 42 or longer than 128 bytes.
    FixedLeaderLength(usize),
    /// Variable leader shorter than 42 or longer than 128 bytes.
    VariableLeaderLength(usize),
}

/// What is wrong with one data type of an otherwise good ensemble.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BlockProblem {
    /// Shorter than its fields (or its cells x beams) need.
    TooShort {
        /// Bytes needed.
        needed: usize,
        /// Bytes present.
        got: usize,
    },
    /// A second block with the same id.
    Duplicate,
    /// An array whose leader (0x0010 or 0x0F01) is missing.
    NoLeader,
}

/// The kind of a [`Diagnostic`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DefectKind {
    /// Bytes that are not part of any PD0 record.
    Junk,
    /// A `7F 7F` header whose record fails the checksum or has an impossible length.
    Corrupt,
    /// A record header whose declared length runs past the end of the input.
    Truncated {
        /// Declared length (header to checksum, excluded), if readable.
        declared: Option<u16>,
    },
    /// A record with a valid checksum that is not a readable ensemble.
    Invalid(InvalidReason),
    /// One data type of a kept ensemble could not be read; it is kept raw in
    /// [`Ensemble::unknown`].
    BadBlock {
        /// Data type id.
        id: u16,
        /// What is wrong.
        problem: BlockProblem,
    },
    /// A verified record that is not an ensemble (e.g. `7F 79` waves
    /// packets), skipped by its length. Not a defect.
    OtherRecord {
        /// Header data-source id.
        source_id: u8,
    },
    /// Reading the input failed; decoding stopped here.
    Io(io::ErrorKind),
}

impl DefectKind {
    /// Everything but [`DefectKind::OtherRecord`] is a defect.
    pub fn is_defect(&self) -> bool {
        !matches!(self, Self::OtherRecord { .. })
    }
}

/// A defect (or skipped record) at a byte offset of the input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, thiserror::Error)]
pub struct Diagnostic {
    /// Byte offset where it starts.
    pub offset: u64,
    /// Bytes it covers (skipped span, or block length for `BadBlock`).
    pub len: u64,
    /// What it is.
    pub kind: DefectKind,
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (at, n) = (self.offset, self.len);
        match self.kind {
            DefectKind::Junk => write!(f, "byte {at}: {n} bytes of junk skipped"),
            DefectKind::Corrupt => write!(
                f,
                "byte {at}: corrupt record (bad checksum or length), {n} bytes skipped"
            ),
            DefectKind::Truncated { declared } => match declared {
                Some(d) => write!(
                    f,
                    "byte {at}: truncated record, {d} bytes declared, {n} present"
                ),
                None => write!(f, "byte {at}: truncated record header, {n} bytes present"),
            },
            DefectKind::Invalid(r) => write!(
                f,
                "byte {at}: record with valid checksum is not an ensemble ({r:?}), {n} bytes skipped"
            ),
            DefectKind::BadBlock { id, problem } => write!(
                f,
                "byte {at}: data type 0x{id:04X} ({n} bytes) unreadable ({problem:?}), kept raw"
            ),
            DefectKind::OtherRecord { source_id } => write!(
                f,
                "byte {at}: record of source 0x{source_id:02X} ({n} bytes) skipped"
            ),
            DefectKind::Io(kind) => write!(f, "byte {at}: read error: {kind}"),
        }
    }
}

/// Counts of diagnostics per kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DefectCounts {
    /// Junk spans.
    pub junk: usize,
    /// Corrupt records.
    pub corrupt: usize,
    /// Truncated records.
    pub truncated: usize,
    /// Checksummed records that are not ensembles.
    pub invalid: usize,
    /// Unreadable data types inside kept ensembles.
    pub bad_block: usize,
    /// Skipped non-ensemble records (not defects).
    pub other_records: usize,
    /// Read errors.
    pub io: usize,
}

impl DefectCounts {
    /// Count one diagnostic of `kind`.
    pub fn add(&mut self, kind: &DefectKind) {
        let slot = match kind {
            DefectKind::Junk => &mut self.junk,
            DefectKind::Corrupt => &mut self.corrupt,
            DefectKind::Truncated { .. } => &mut self.truncated,
            DefectKind::Invalid(_) => &mut self.invalid,
            DefectKind::BadBlock { .. } => &mut self.bad_block,
            DefectKind::OtherRecord { .. } => &mut self.other_records,
            DefectKind::Io(_) => &mut self.io,
        };
        *slot += 1;
    }

    /// Number of defects (everything but skipped non-ensemble records).
    pub fn defects(&self) -> usize {
        self.junk + self.corrupt + self.truncated + self.invalid + self.bad_block + self.io
    }
}

/// Everything read from an input: the ensembles, and what was wrong.
#[derive(Debug, Clone, Default)]
pub struct Decoded {
    /// The ensembles, in input order.
    pub ensembles: Vec<Ensemble>,
    /// Diagnostics, in input order.
    pub diagnostics: Vec<Diagnostic>,
    /// Diagnostics counted per kind.
    pub counts: DefectCounts,
    /// Bytes read.
    pub bytes: u64,
}

impl Decoded {
    fn push(&mut self, item: Result<Ensemble, Diagnostic>) {
        match item {
            Ok(e) => self.ensembles.push(e),
            Err(d) => {
                self.counts.add(&d.kind);
                self.diagnostics.push(d);
            }
        }
    }

    /// The first defect, if any (skipped non-ensemble records are not defects).
    pub fn first_defect(&self) -> Option<&Diagnostic> {
        self.diagnostics.iter().find(|d| d.kind.is_defect())
    }
}

/// A file could not be read.
#[derive(Debug, thiserror::Error)]
#[error("cannot read {}: {source}", path.display())]
pub struct FileError {
    /// The file.
    pub path: PathBuf,
    /// The cause.
    #[source]
    pub source: io::Error,
}

/// A defect in strict mode, with the file it is in.
#[derive(Debug, thiserror::Error)]
pub enum StrictError {
    /// The file could not be read.
    #[error(transparent)]
    File(#[from] FileError),
    /// The first defect.
    #[error("{}: {diagnostic}", path.display())]
    Defect {
        /// The file.
        path: PathBuf,
        /// The defect.
        diagnostic: Diagnostic,
    },
}

/// Decode every ensemble in `bytes`. Never fails: defects are in
/// [`Decoded::diagnostics`], and every intact ensemble is returned.
pub fn decode(bytes: &[u8]) -> Decoded {
    let mut out = Decoded {
        bytes: bytes.len() as u64,
        ensembles: Vec::with_capacity(bytes.len() / 600 + 1),
        ..Decoded::default()
    };
    let mut scanner = Scanner::default();
    let mut rest = bytes;
    while !rest.is_empty() {
        let used = scanner.step(rest, true, &mut |item| out.push(item));
        rest = rest.get(used..).unwrap_or_default();
    }
    scanner.finish(&mut |item| out.push(item));
    out
}

/// Decode `bytes`, failing on the first defect (skipped non-ensemble records
/// such as `7F 79` waves packets are not defects).
pub fn decode_strict(bytes: &[u8]) -> Result<Vec<Ensemble>, Diagnostic> {
    let decoded = decode(bytes);
    match decoded.first_defect() {
        Some(d) => Err(*d),
        None => Ok(decoded.ensembles),
    }
}

/// Read and decode a file (see [`decode`]), streamed from disk: memory
/// holds the decoded ensembles, never the file's bytes.
pub fn decode_file(path: &Path) -> Result<Decoded, FileError> {
    let file = std::fs::File::open(path).map_err(|source| FileError {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(Decoder::new(file).into_decoded())
}

/// Read and decode a file, failing on its first defect.
pub fn decode_file_strict(path: &Path) -> Result<Vec<Ensemble>, StrictError> {
    let decoded = decode_file(path)?;
    match decoded.first_defect() {
        Some(d) => Err(StrictError::Defect {
            path: path.to_path_buf(),
            diagnostic: *d,
        }),
        None => Ok(decoded.ensembles),
    }
}

/// Streaming decoder over any reader: yields ensembles and diagnostics in
/// input order, holding at most one record (<= 64 KiB) plus one read chunk.
pub struct Decoder<R> {
    reader: R,
    buf: Vec<u8>,
    start: usize,
    eof: bool,
    scanner: Scanner,
    queue: VecDeque<Result<Ensemble, Diagnostic>>,
}

const CHUNK: usize = 1 << 16;

impl<R: Read> Decoder<R> {
    /// A decoder reading from `reader`.
    pub fn new(reader: R) -> Self {
        Self {
            reader,
            buf: Vec::with_capacity(2 * CHUNK),
            start: 0,
            eof: false,
            scanner: Scanner::default(),
            queue: VecDeque::new(),
        }
    }

    /// The bytes consumed from the reader so far.
    pub fn bytes_read(&self) -> u64 {
        self.scanner.pos
    }

    /// Read the rest of the input into a [`Decoded`].
    pub fn into_decoded(self) -> Decoded {
        let mut out = Decoded::default();
        let mut this = self;
        for item in this.by_ref() {
            out.push(item);
        }
        out.bytes = this.scanner.pos;
        out
    }

    fn fill(&mut self) {
        if self.start > 0 {
            self.buf.drain(..self.start);
            self.start = 0;
        }
        let old = self.buf.len();
        self.buf.resize(old + CHUNK, 0);
        loop {
            match self
                .reader
                .read(self.buf.get_mut(old..).unwrap_or_default())
            {
                Ok(0) => {
                    self.eof = true;
                    self.buf.truncate(old);
                    return;
                }
                Ok(n) => {
                    self.buf.truncate(old + n);
                    return;
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => {
                    self.buf.truncate(old);
                    self.eof = true;
                    let at = self.scanner.pos + (old - self.start) as u64;
                    self.queue.push_back(Err(Diagnostic {
                        offset: at,
                        len: 0,
                        kind: DefectKind::Io(e.kind()),
                    }));
                    return;
                }
            }
        }
    }
}

impl<R: Read> Iterator for Decoder<R> {
    type Item = Result<Ensemble, Diagnostic>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(item) = self.queue.pop_front() {
                return Some(item);
            }
            let data = self.buf.get(self.start..).unwrap_or_default();
            if data.is_empty() && self.eof {
                let queue = &mut self.queue;
                self.scanner.finish(&mut |item| queue.push_back(item));
                return self.queue.pop_front();
            }
            let queue = &mut self.queue;
            let used = if data.is_empty() {
                0
            } else {
                self.scanner
                    .step(data, self.eof, &mut |item| queue.push_back(item))
            };
            if used == 0 {
                self.fill();
            } else {
                self.start += used;
            }
        }
    }
}

/// Why a byte does not start a good record (the first one names a skipped span).
#[derive(Debug, Clone, Copy)]
enum Cause {
    Junk,
    Corrupt,
    Truncated(Option<u16>),
    Invalid(InvalidReason),
}

enum Probe {
    NeedMore,
    Skip(Cause, usize),
    Record { len: usize, source: u8 },
}

/// Data-source ids of records we recognise: ensembles (0x7F, Thurnherr's
/// edited 0xE0 and patched 0xA0..0xA7) and Workhorse waves packets (0x79).
fn known_source(id: u8) -> bool {
    is_ensemble_source(id) || id == 0x79
}

fn is_ensemble_source(id: u8) -> bool {
    matches!(id, ids::HEADER | 0xE0 | 0xA0..=0xA7)
}

fn le16(data: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_le_bytes([*data.get(at)?, *data.get(at + 1)?]))
}

/// Look at the record that may start at `data[0]`.
fn probe(data: &[u8], eof: bool) -> Probe {
    let Some(&first) = data.first() else {
        return Probe::NeedMore;
    };
    if first != ids::HEADER {
        let n = data
            .iter()
            .position(|&b| b == ids::HEADER)
            .unwrap_or(data.len());
        return Probe::Skip(Cause::Junk, n);
    }
    let source = data.get(1).copied();
    let header_cause = if source.is_some_and(known_source) {
        Cause::Corrupt
    } else {
        Cause::Junk
    };
    if data.len() < 6 {
        if !eof {
            return Probe::NeedMore;
        }
        let cause = if source.is_none_or(known_source) {
            Cause::Truncated(le16(data, 2))
        } else {
            Cause::Junk
        };
        return Probe::Skip(cause, 1);
    }
    let nbytes = usize::from(le16(data, 2).unwrap_or(0));
    let n_types = usize::from(data.get(5).copied().unwrap_or(0));
    let header_len = 6 + 2 * n_types;
    if n_types == 0 || nbytes < header_len + 2 {
        return Probe::Skip(header_cause, 1);
    }
    let Some(record) = data.get(..nbytes + 2) else {
        if !eof {
            return Probe::NeedMore;
        }
        let cause = match header_cause {
            Cause::Corrupt => Cause::Truncated(Some(nbytes as u16)),
            other => other,
        };
        return Probe::Skip(cause, 1);
    };
    let body = record.get(..nbytes).unwrap_or_default();
    let sum = body.iter().map(|&b| u32::from(b)).sum::<u32>() as u16;
    if le16(record, nbytes) != Some(sum) {
        return Probe::Skip(header_cause, 1);
    }
    let mut prev = header_len - 1;
    for k in 0..n_types {
        let off = usize::from(le16(record, 6 + 2 * k).unwrap_or(0));
        if off <= prev || off < header_len || off + 2 > nbytes {
            return Probe::Skip(Cause::Invalid(InvalidReason::BadOffsets), 1);
        }
        prev = off;
    }
    Probe::Record {
        len: nbytes + 2,
        source: source.unwrap_or(0),
    }
}

/// The resynchronising state machine shared by [`decode`] and [`Decoder`].
#[derive(Default)]
struct Scanner {
    /// Absolute offset of the next unread byte.
    pos: u64,
    /// An open span of skipped bytes: its start and the cause at its start.
    span: Option<(u64, Cause)>,
    diags: Vec<Diagnostic>,
}

type Emit<'a> = dyn FnMut(Result<Ensemble, Diagnostic>) + 'a;

impl Scanner {
    /// Consume one record or skipped run from `data` (which starts at
    /// `self.pos`); returns the bytes consumed, 0 if more input is needed.
    fn step(&mut self, data: &[u8], eof: bool, emit: &mut Emit<'_>) -> usize {
        match probe(data, eof) {
            Probe::NeedMore => 0,
            Probe::Skip(cause, n) => self.skip(cause, n),
            Probe::Record { len, source } => {
                let record = data.get(..len).unwrap_or_default();
                if !is_ensemble_source(source) {
                    self.close_span(emit);
                    emit(Err(Diagnostic {
                        offset: self.pos,
                        len: len as u64,
                        kind: DefectKind::OtherRecord { source_id: source },
                    }));
                    self.pos += len as u64;
                    return len;
                }
                self.diags.clear();
                match parse_ensemble(record, self.pos, &mut self.diags) {
                    Ok(ensemble) => {
                        self.close_span(emit);
                        for d in self.diags.drain(..) {
                            emit(Err(d));
                        }
                        emit(Ok(ensemble));
                        self.pos += len as u64;
                        len
                    }
                    Err(reason) => self.skip(Cause::Invalid(reason), 1),
                }
            }
        }
    }

    fn skip(&mut self, cause: Cause, n: usize) -> usize {
        if self.span.is_none() {
            self.span = Some((self.pos, cause));
        }
        self.pos += n as u64;
        n
    }

    /// Report the open span, if any. A span closed by a good record cannot
    /// have been a truncated tail: its header was corrupt.
    fn close_span(&mut self, emit: &mut Emit<'_>) {
        self.emit_span(false, emit);
    }

    /// End of input: report the open span.
    fn finish(&mut self, emit: &mut Emit<'_>) {
        self.emit_span(true, emit);
    }

    fn emit_span(&mut self, at_end: bool, emit: &mut Emit<'_>) {
        if let Some((start, cause)) = self.span.take() {
            let kind = match cause {
                Cause::Junk => DefectKind::Junk,
                Cause::Corrupt => DefectKind::Corrupt,
                Cause::Truncated(declared) if at_end => DefectKind::Truncated { declared },
                Cause::Truncated(_) => DefectKind::Corrupt,
                Cause::Invalid(r) => DefectKind::Invalid(r),
            };
            emit(Err(Diagnostic {
                offset: start,
                len: self.pos - start,
                kind,
            }));
        }
    }
}

/// Little-endian reader over one data type; reads past the end give 0 (the
/// callers check lengths first, so that never happens on accepted blocks).
struct Fields<'a> {
    data: &'a [u8],
    at: usize,
}

impl<'a> Fields<'a> {
    fn new(data: &'a [u8], at: usize) -> Self {
        Self { data, at }
    }
    fn bytes<const N: usize>(&mut self) -> [u8; N] {
        let mut out = [0; N];
        if let Some(src) = self.data.get(self.at..self.at + N) {
            out.copy_from_slice(src);
        }
        self.at += N;
        out
    }
    fn u8(&mut self) -> u8 {
        self.bytes::<1>()[0]
    }
    fn u16(&mut self) -> u16 {
        u16::from_le_bytes(self.bytes())
    }
    fn i16(&mut self) -> i16 {
        i16::from_le_bytes(self.bytes())
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.bytes())
    }
    fn u16x4(&mut self) -> [u16; 4] {
        std::array::from_fn(|_| self.u16())
    }
    fn i16x4(&mut self) -> [i16; 4] {
        std::array::from_fn(|_| self.i16())
    }
    /// Read a field only if the block holds all of it.
    fn opt<T>(&mut self, size: usize, read: impl FnOnce(&mut Self) -> T) -> Option<T> {
        (self.at + size <= self.data.len()).then(|| read(self))
    }
    fn rest(&self) -> Vec<u8> {
        self.data.get(self.at..).unwrap_or_default().to_vec()
    }
}

fn parse_fixed(b: &[u8]) -> FixedLeader {
    let mut f = Fields::new(b, 0);
    let mut fl = FixedLeader {
        second_profile: f.u16() == ids::FIXED_LEADER_2,
        fw_version: f.u8(),
        fw_revision: f.u8(),
        system_config: f.u16(),
        real_sim_flag: f.u8(),
        lag_length: f.u8(),
        n_beams: f.u8(),
        n_cells: f.u8(),
        pings_per_ensemble: f.u16(),
        cell_size_cm: f.u16(),
        blank_cm: f.u16(),
        profiling_mode: f.u8(),
        low_corr_threshold: f.u8(),
        code_reps: f.u8(),
        percent_good_min: f.u8(),
        error_velocity_max_mm_s: f.u16(),
        time_per_ping: f.bytes(),
        coord_transform: f.u8(),
        heading_alignment_cdeg: f.i16(),
        heading_bias_cdeg: f.i16(),
        sensor_source: f.u8(),
        sensors_available: f.u8(),
        bin1_distance_cm: f.u16(),
        xmit_pulse_cm: f.u16(),
        ref_layer: f.bytes(),
        false_target_threshold: f.u8(),
        spare_39: f.u8(),
        xmit_lag_cm: f.u16(),
        ..FixedLeader::default()
    };
    // Optional tail fields, each read only if all earlier ones were.
    fl.cpu_board_serial = f.opt(8, |f| f.bytes());
    if fl.cpu_board_serial.is_some() {
        fl.system_bandwidth = f.opt(2, Fields::u16);
    }
    if fl.system_bandwidth.is_some() {
        fl.system_power = f.opt(1, Fields::u8);
    }
    if fl.system_power.is_some() {
        fl.spare_53 = f.opt(1, Fields::u8);
    }
    if fl.spare_53.is_some() {
        fl.serial_number = f.opt(4, Fields::u32);
    }
    if fl.serial_number.is_some() {
        fl.beam_angle = f.opt(1, Fields::u8);
    }
    fl.extra = f.rest();
    fl
}

fn parse_variable(b: &[u8]) -> VariableLeader {
    let mut f = Fields::new(b, 0);
    let mut vl = VariableLeader {
        second_profile: f.u16() == ids::VARIABLE_LEADER_2,
        number_lsb: f.u16(),
        rtc: f.bytes(),
        number_msb: f.u8(),
        bit_result: f.u16(),
        sound_speed_m_s: f.u16(),
        depth_dm: f.u16(),
        heading_cdeg: f.u16(),
        pitch_cdeg: f.i16(),
        roll_cdeg: f.i16(),
        salinity_ppt: f.u16(),
        temperature_cdeg_c: f.i16(),
        min_preping_wait: f.bytes(),
        heading_std_deg: f.u8(),
        pitch_std_ddeg: f.u8(),
        roll_std_ddeg: f.u8(),
        adc: f.bytes(),
        ..VariableLeader::default()
    };
    vl.error_status = f.opt(4, Fields::u32);
    if vl.error_status.is_some() {
        vl.reserved_46 = f.opt(2, Fields::u16);
    }
    if vl.reserved_46.is_some() {
        vl.pressure_da_pa = f.opt(4, Fields::u32);
    }
    if vl.pressure_da_pa.is_some() {
        vl.pressure_variance_da_pa = f.opt(4, Fields::u32);
    }
    if vl.pressure_variance_da_pa.is_some() {
        vl.spare_56 = f.opt(1, Fields::u8);
    }
    if vl.spare_56.is_some() {
        vl.rtc_y2k = f.opt(8, |f| f.bytes());
    }
    vl.extra = f.rest();
    vl
}

/// Bytes a bottom-track block needs for its fixed part (through the
/// reference-layer percent good).
const BT_MIN_LEN: usize = 70;

fn parse_bottom_track(b: &[u8]) -> BottomTrack {
    let mut f = Fields::new(b, 2);
    let mut bt = BottomTrack {
        pings_per_ensemble: f.u16(),
        delay_before_reacquire: f.u16(),
        corr_min: f.u8(),
        eval_amp_min: f.u8(),
        percent_good_min: f.u8(),
        mode: f.u8(),
        error_velocity_max_mm_s: f.u16(),
        reserved_12: f.bytes(),
        range_lsb_cm: f.u16x4(),
        velocity_mm_s: f.i16x4(),
        correlation: f.bytes(),
        eval_amp: f.bytes(),
        percent_good: f.bytes(),
        ref_layer_dm: std::array::from_fn(|_| f.u16()),
        ref_velocity_mm_s: f.i16x4(),
        ref_correlation: f.bytes(),
        ref_echo: f.bytes(),
        ref_percent_good: f.bytes(),
        ..BottomTrack::default()
    };
    bt.max_depth_dm = f.opt(2, Fields::u16);
    if bt.max_depth_dm.is_some() {
        bt.rssi = f.opt(4, |f| f.bytes());
    }
    if bt.rssi.is_some() {
        bt.gain = f.opt(1, Fields::u8);
    }
    if bt.gain.is_some() {
        bt.range_msb = f.opt(4, |f| f.bytes());
    }
    bt.extra = f.rest();
    bt
}

fn i16_values(b: &[u8], n: usize) -> Option<Vec<i16>> {
    let bytes = b.get(2..2 + 2 * n)?;
    Some(
        bytes
            .chunks_exact(2)
            .map(|c| i16::from_le_bytes([c[0], c[1]]))
            .collect(),
    )
}

fn u8_values(b: &[u8], n: usize) -> Option<Vec<u8>> {
    Some(b.get(2..2 + n)?.to_vec())
}

/// Roles of data types whose decoding depends on a leader.
#[derive(Default)]
struct Seen {
    ids: Vec<u16>,
}

impl Seen {
    /// True the first time `id` is seen.
    fn first(&mut self, id: u16) -> bool {
        if self.ids.contains(&id) {
            false
        } else {
            self.ids.push(id);
            true
        }
    }
}

/// Parse one known data block (not a leader) into `e`: the arrays sized by
/// the fixed leader (`e.fixed`), those of the surface layer and the
/// vertical beam by their leaders' cell counts (`None`: no leader).
fn parse_block(
    e: &mut Ensemble,
    id: u16,
    b: &[u8],
    surface_cells: Option<usize>,
    beam5_cells: Option<usize>,
) -> Result<(), BlockProblem> {
    let n_cells = usize::from(e.fixed.n_cells);
    let n_beams = usize::from(e.fixed.n_beams);
    let cb = n_cells * n_beams;
    let too_short = |needed: usize| BlockProblem::TooShort {
        needed,
        got: b.len(),
    };
    let need_leader = |cells: Option<usize>, size: usize| match cells {
        None => Err(BlockProblem::NoLeader),
        Some(c) => Ok(2 + c * size),
    };
    match id {
        ids::VELOCITY => i16_values(b, cb)
            .map(|v| e.velocity = Some(CellBeam::with(n_cells, n_beams, v)))
            .ok_or(too_short(2 + 2 * cb)),
        ids::CORRELATION | ids::ECHO | ids::PERCENT_GOOD | ids::STATUS => u8_values(b, cb)
            .map(|v| {
                let a = Some(CellBeam::with(n_cells, n_beams, v));
                match id {
                    ids::CORRELATION => e.correlation = a,
                    ids::ECHO => e.echo = a,
                    ids::PERCENT_GOOD => e.percent_good = a,
                    _ => e.status = a,
                }
            })
            .ok_or(too_short(2 + cb)),
        ids::BOTTOM_TRACK => {
            if b.len() >= BT_MIN_LEN {
                e.bottom_track = Some(parse_bottom_track(b));
                Ok(())
            } else {
                Err(too_short(BT_MIN_LEN))
            }
        }
        ids::VERTICAL_RANGE => {
            if b.len() >= 9 {
                let mut f = Fields::new(b, 2);
                e.vertical_range = Some(VerticalRange {
                    eval_amp: f.u8(),
                    rssi: f.u8(),
                    range_mm: f.u32(),
                    status: f.u8(),
                    extra: f.rest(),
                });
                Ok(())
            } else {
                Err(too_short(9))
            }
        }
        ids::SURFACE_VELOCITY
        | ids::SURFACE_CORRELATION
        | ids::SURFACE_ECHO
        | ids::SURFACE_PERCENT_GOOD => {
            let size = if id == ids::SURFACE_VELOCITY { 2 } else { 1 };
            need_leader(surface_cells.map(|c| c * n_beams), size).and_then(|needed| {
                let cells = surface_cells.unwrap_or(0);
                let s = e.surface_layer.get_or_insert_with(SurfaceLayer::default);
                if id == ids::SURFACE_VELOCITY {
                    let v = i16_values(b, cells * n_beams).ok_or(too_short(needed))?;
                    s.velocity = Some(CellBeam::with(cells, n_beams, v));
                } else {
                    let v = u8_values(b, cells * n_beams).ok_or(too_short(needed))?;
                    let a = Some(CellBeam::with(cells, n_beams, v));
                    match id {
                        ids::SURFACE_CORRELATION => s.correlation = a,
                        ids::SURFACE_ECHO => s.echo = a,
                        _ => s.percent_good = a,
                    }
                }
                Ok(())
            })
        }
        ids::BEAM5_VELOCITY
        | ids::BEAM5_CORRELATION
        | ids::BEAM5_ECHO
        | ids::BEAM5_PERCENT_GOOD => {
            let size = if id == ids::BEAM5_VELOCITY { 2 } else { 1 };
            need_leader(beam5_cells, size).and_then(|needed| {
                let cells = beam5_cells.unwrap_or(0);
                let v5 = e.vertical_beam.get_or_insert_with(VerticalBeam::default);
                if id == ids::BEAM5_VELOCITY {
                    v5.velocity = Some(i16_values(b, cells).ok_or(too_short(needed))?);
                } else {
                    let v = Some(u8_values(b, cells).ok_or(too_short(needed))?);
                    match id {
                        ids::BEAM5_CORRELATION => v5.correlation = v,
                        ids::BEAM5_ECHO => v5.echo = v,
                        _ => v5.percent_good = v,
                    }
                }
                Ok(())
            })
        }
        // A 0x0010 / 0x0F01 leader too short to read.
        _ => Err(too_short(if id == ids::SURFACE_LEADER { 7 } else { 10 })),
    }
}

/// Decode one verified record (header at `record[0]`, checksum included).
fn parse_ensemble(
    record: &[u8],
    offset: u64,
    diags: &mut Vec<Diagnostic>,
) -> Result<Ensemble, InvalidReason> {
    let nbytes = record.len() - 2;
    let n_types = usize::from(record.get(5).copied().unwrap_or(0));
    let block = |k: usize| -> (usize, &[u8]) {
        let start = usize::from(le16(record, 6 + 2 * k).unwrap_or(0));
        let end = if k + 1 < n_types {
            usize::from(le16(record, 8 + 2 * k).unwrap_or(0))
        } else {
            nbytes
        };
        (start, record.get(start..end).unwrap_or_default())
    };
    let id_of = |b: &[u8]| le16(b, 0).unwrap_or(0);

    let find = |ids: [u16; 2]| {
        ids.iter()
            .find_map(|&want| (0..n_types).find(|&k| id_of(block(k).1) == want))
    };
    let fixed_k =
        find([ids::FIXED_LEADER, ids::FIXED_LEADER_2]).ok_or(InvalidReason::NoFixedLeader)?;
    let variable_k = find([ids::VARIABLE_LEADER, ids::VARIABLE_LEADER_2])
        .ok_or(InvalidReason::NoVariableLeader)?;
    let fb = block(fixed_k).1;
    if !(42..=MAX_LEADER_LEN).contains(&fb.len()) {
        return Err(InvalidReason::FixedLeaderLength(fb.len()));
    }
    let vb = block(variable_k).1;
    if !(42..=MAX_LEADER_LEN).contains(&vb.len()) {
        return Err(InvalidReason::VariableLeaderLength(vb.len()));
    }
    let fixed = parse_fixed(fb);
    let mut e = Ensemble {
        offset,
        source_id: record.get(1).copied().unwrap_or(0),
        variable: parse_variable(vb),
        fixed,
        ..Ensemble::default()
    };

    // Leaders of the secondary profiles come first: their arrays need them.
    let surface_k =
        find([ids::SURFACE_LEADER, ids::SURFACE_LEADER]).filter(|&k| block(k).1.len() >= 7);
    if let Some(k) = surface_k {
        let mut f = Fields::new(block(k).1, 2);
        e.surface_layer = Some(SurfaceLayer {
            n_cells: f.u8(),
            cell_size_cm: f.u16(),
            bin1_distance_cm: f.u16(),
            extra: f.rest(),
            ..SurfaceLayer::default()
        });
    }
    let beam5_k = find([ids::BEAM5_LEADER, ids::BEAM5_LEADER]).filter(|&k| block(k).1.len() >= 10);
    if let Some(k) = beam5_k {
        let mut f = Fields::new(block(k).1, 2);
        e.vertical_beam = Some(VerticalBeam {
            n_cells: f.u16(),
            n_pings: f.u16(),
            cell_size_cm: f.u16(),
            bin1_distance_cm: f.u16(),
            extra: f.rest(),
            ..VerticalBeam::default()
        });
    }
    let surface_cells = e.surface_layer.as_ref().map(|s| usize::from(s.n_cells));
    let beam5_cells = e.vertical_beam.as_ref().map(|v| usize::from(v.n_cells));

    let mut seen = Seen::default();
    for k in 0..n_types {
        let (start, b) = block(k);
        let id = id_of(b);
        if k == fixed_k || k == variable_k || Some(k) == surface_k || Some(k) == beam5_k {
            seen.first(id);
            continue;
        }
        let known = matches!(
            id,
            ids::FIXED_LEADER
                | ids::VARIABLE_LEADER
                | ids::VELOCITY
                | ids::CORRELATION
                | ids::ECHO
                | ids::PERCENT_GOOD
                | ids::STATUS
                | ids::BOTTOM_TRACK
                | ids::SURFACE_LEADER
                | ids::SURFACE_VELOCITY
                | ids::SURFACE_CORRELATION
                | ids::SURFACE_ECHO
                | ids::SURFACE_PERCENT_GOOD
                | ids::BEAM5_LEADER
                | ids::BEAM5_VELOCITY
                | ids::BEAM5_CORRELATION
                | ids::BEAM5_ECHO
                | ids::BEAM5_PERCENT_GOOD
                | ids::VERTICAL_RANGE
        );
        let mut problem = None;
        if known && !seen.first(id) {
            problem = Some(BlockProblem::Duplicate);
        } else if known {
            problem = parse_block(&mut e, id, b, surface_cells, beam5_cells).err();
        }
        if let Some(problem) = problem {
            diags.push(Diagnostic {
                offset: offset + start as u64,
                len: b.len() as u64,
                kind: DefectKind::BadBlock { id, problem },
            });
        }
        if !known || problem.is_some() {
            e.unknown
                .push((id, b.get(2..).unwrap_or_default().to_vec()));
        }
    }
    Ok(e)
}

impl<T> CellBeam<T> {
    fn with(n_cells: usize, n_beams: usize, data: Vec<T>) -> Self {
        Self {
            n_cells,
            n_beams,
            data,
        }
    }
}
