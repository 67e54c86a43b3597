//! Writing ensembles as PD0.

use crate::ensemble::{CellBeam, Ensemble};
use crate::ids;

/// Why an ensemble cannot be written as PD0.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum EncodeError {
    /// More than 255 data types.
    #[error("{0} data types, PD0 allows at most 255")]
    TooManyTypes(usize),
    /// Longer than the 16-bit length field allows.
    #[error("ensemble of {0} bytes, PD0 allows at most 65535")]
    TooLong(usize),
    /// An array whose shape differs from what its leader declares.
    #[error(
        "data type 0x{id:04X} has {cells} x {beams} values, its leader declares {want_cells} x {want_beams}"
    )]
    Shape {
        /// Data type id.
        id: u16,
        /// Cells in the array.
        cells: usize,
        /// Beams in the array.
        beams: usize,
        /// Cells the leader declares.
        want_cells: usize,
        /// Beams the leader declares.
        want_beams: usize,
    },
}

/// Encode one ensemble as a PD0 record (header, data types, checksum).
///
/// Data types are written in a fixed order: fixed and variable leader,
/// velocity, correlation, echo, percent good, status, bottom track, surface
/// layer (0x0010, 0x0110..0x0410), vertical beam (0x0F01, 0x0A00..0x0D00),
/// vertical range (0x4100), then [`Ensemble::unknown`] in order. Optional
/// leader and bottom-track fields are written up to the first `None`,
/// followed by the block's `extra` bytes. No reserved bytes are added
/// before the checksum (put them in the last block's `extra` for a
/// byte-exact Workhorse layout: real LADCP ensembles end with a bottom-track
/// block whose `extra` holds them). [`Ensemble::offset`] is not written.
pub fn encode(e: &Ensemble) -> Result<Vec<u8>, EncodeError> {
    let mut out = Vec::new();
    encode_into(e, &mut out)?;
    Ok(out)
}

/// [`encode`], appending to `out` (on error `out` is left unchanged).
pub fn encode_into(e: &Ensemble, out: &mut Vec<u8>) -> Result<(), EncodeError> {
    check_shapes(e)?;
    let mut blocks: Vec<Vec<u8>> = Vec::new();
    blocks.push(fixed_leader(e));
    blocks.push(variable_leader(e));
    let arrays = [
        (ids::ECHO, &e.echo),
        (ids::PERCENT_GOOD, &e.percent_good),
        (ids::STATUS, &e.status),
    ];
    if let Some(v) = &e.velocity {
        blocks.push(i16_block(ids::VELOCITY, &v.data));
    }
    if let Some(c) = &e.correlation {
        blocks.push(u8_block(ids::CORRELATION, &c.data));
    }
    for (id, a) in arrays {
        if let Some(a) = a {
            blocks.push(u8_block(id, &a.data));
        }
    }
    if let Some(bt) = &e.bottom_track {
        let mut b = id_bytes(ids::BOTTOM_TRACK);
        push16(&mut b, bt.pings_per_ensemble);
        push16(&mut b, bt.delay_before_reacquire);
        b.extend([bt.corr_min, bt.eval_amp_min, bt.percent_good_min, bt.mode]);
        push16(&mut b, bt.error_velocity_max_mm_s);
        b.extend(bt.reserved_12);
        bt.range_lsb_cm.iter().for_each(|&r| push16(&mut b, r));
        bt.velocity_mm_s
            .iter()
            .for_each(|&v| push16(&mut b, v as u16));
        b.extend(bt.correlation);
        b.extend(bt.eval_amp);
        b.extend(bt.percent_good);
        bt.ref_layer_dm.iter().for_each(|&r| push16(&mut b, r));
        bt.ref_velocity_mm_s
            .iter()
            .for_each(|&v| push16(&mut b, v as u16));
        b.extend(bt.ref_correlation);
        b.extend(bt.ref_echo);
        b.extend(bt.ref_percent_good);
        if let Some(d) = bt.max_depth_dm {
            push16(&mut b, d);
            if let Some(rssi) = bt.rssi {
                b.extend(rssi);
                if let Some(g) = bt.gain {
                    b.push(g);
                    if let Some(msb) = bt.range_msb {
                        b.extend(msb);
                    }
                }
            }
        }
        b.extend(&bt.extra);
        blocks.push(b);
    }
    if let Some(s) = &e.surface_layer {
        let mut b = id_bytes(ids::SURFACE_LEADER);
        b.push(s.n_cells);
        push16(&mut b, s.cell_size_cm);
        push16(&mut b, s.bin1_distance_cm);
        b.extend(&s.extra);
        blocks.push(b);
        if let Some(v) = &s.velocity {
            blocks.push(i16_block(ids::SURFACE_VELOCITY, &v.data));
        }
        for (id, a) in [
            (ids::SURFACE_CORRELATION, &s.correlation),
            (ids::SURFACE_ECHO, &s.echo),
            (ids::SURFACE_PERCENT_GOOD, &s.percent_good),
        ] {
            if let Some(a) = a {
                blocks.push(u8_block(id, &a.data));
            }
        }
    }
    if let Some(v5) = &e.vertical_beam {
        let mut b = id_bytes(ids::BEAM5_LEADER);
        for x in [v5.n_cells, v5.n_pings, v5.cell_size_cm, v5.bin1_distance_cm] {
            push16(&mut b, x);
        }
        b.extend(&v5.extra);
        blocks.push(b);
        if let Some(v) = &v5.velocity {
            blocks.push(i16_block(ids::BEAM5_VELOCITY, v));
        }
        for (id, a) in [
            (ids::BEAM5_CORRELATION, &v5.correlation),
            (ids::BEAM5_ECHO, &v5.echo),
            (ids::BEAM5_PERCENT_GOOD, &v5.percent_good),
        ] {
            if let Some(a) = a {
                blocks.push(u8_block(id, a));
            }
        }
    }
    if let Some(r) = &e.vertical_range {
        let mut b = id_bytes(ids::VERTICAL_RANGE);
        b.extend([r.eval_amp, r.rssi]);
        b.extend(r.range_mm.to_le_bytes());
        b.push(r.status);
        b.extend(&r.extra);
        blocks.push(b);
    }
    for (id, raw) in &e.unknown {
        let mut b = id_bytes(*id);
        b.extend(raw);
        blocks.push(b);
    }

    let n_types = blocks.len();
    if n_types > 255 {
        return Err(EncodeError::TooManyTypes(n_types));
    }
    let header_len = 6 + 2 * n_types;
    let nbytes = header_len + blocks.iter().map(Vec::len).sum::<usize>();
    if nbytes > usize::from(u16::MAX) {
        return Err(EncodeError::TooLong(nbytes));
    }
    let start = out.len();
    out.reserve(nbytes + 2);
    out.extend([ids::HEADER, e.source_id]);
    push16(out, nbytes as u16);
    out.extend([0, n_types as u8]);
    let mut at = header_len;
    for b in &blocks {
        push16(out, at as u16);
        at += b.len();
    }
    for b in &blocks {
        out.extend(b);
    }
    let sum = out
        .get(start..)
        .unwrap_or_default()
        .iter()
        .map(|&b| u32::from(b))
        .sum::<u32>() as u16;
    push16(out, sum);
    Ok(())
}

fn check_shapes(e: &Ensemble) -> Result<(), EncodeError> {
    let beams = usize::from(e.fixed.n_beams);
    let cells = usize::from(e.fixed.n_cells);
    let check = |id: u16, shape: Option<(usize, usize)>, want: (usize, usize)| match shape {
        Some((c, b)) if (c, b) != want => Err(EncodeError::Shape {
            id,
            cells: c,
            beams: b,
            want_cells: want.0,
            want_beams: want.1,
        }),
        _ => Ok(()),
    };
    fn dims<T>(a: &Option<CellBeam<T>>) -> Option<(usize, usize)> {
        a.as_ref().map(|a| {
            if a.data.len() == a.n_cells * a.n_beams {
                (a.n_cells, a.n_beams)
            } else {
                (a.data.len(), 1)
            }
        })
    }
    let main = (cells, beams);
    check(ids::VELOCITY, dims(&e.velocity), main)?;
    check(ids::CORRELATION, dims(&e.correlation), main)?;
    check(ids::ECHO, dims(&e.echo), main)?;
    check(ids::PERCENT_GOOD, dims(&e.percent_good), main)?;
    check(ids::STATUS, dims(&e.status), main)?;
    if let Some(s) = &e.surface_layer {
        let want = (usize::from(s.n_cells), beams);
        check(ids::SURFACE_VELOCITY, dims(&s.velocity), want)?;
        check(ids::SURFACE_CORRELATION, dims(&s.correlation), want)?;
        check(ids::SURFACE_ECHO, dims(&s.echo), want)?;
        check(ids::SURFACE_PERCENT_GOOD, dims(&s.percent_good), want)?;
    }
    if let Some(v) = &e.vertical_beam {
        let want = (usize::from(v.n_cells), 1);
        check(
            ids::BEAM5_VELOCITY,
            v.velocity.as_ref().map(|x| (x.len(), 1)),
            want,
        )?;
        check(
            ids::BEAM5_CORRELATION,
            v.correlation.as_ref().map(|x| (x.len(), 1)),
            want,
        )?;
        check(ids::BEAM5_ECHO, v.echo.as_ref().map(|x| (x.len(), 1)), want)?;
        check(
            ids::BEAM5_PERCENT_GOOD,
            v.percent_good.as_ref().map(|x| (x.len(), 1)),
            want,
        )?;
    }
    Ok(())
}

fn push16(b: &mut Vec<u8>, x: u16) {
    b.extend(x.to_le_bytes());
}

fn id_bytes(id: u16) -> Vec<u8> {
    id.to_le_bytes().to_vec()
}

fn i16_block(id: u16, data: &[i16]) -> Vec<u8> {
    let mut b = Vec::with_capacity(2 + 2 * data.len());
    push16(&mut b, id);
    data.iter().for_each(|&v| push16(&mut b, v as u16));
    b
}

fn u8_block(id: u16, data: &[u8]) -> Vec<u8> {
    let mut b = Vec::with_capacity(2 + data.len());
    push16(&mut b, id);
    b.extend(data);
    b
}

fn fixed_leader(e: &Ensemble) -> Vec<u8> {
    let f = &e.fixed;
    let mut b = id_bytes(if f.second_profile {
        ids::FIXED_LEADER_2
    } else {
        ids::FIXED_LEADER
    });
    b.extend([
        f.fw_version,
        f.fw_revision,
        (f.system_config & 0xFF) as u8,
        (f.system_config >> 8) as u8,
        f.real_sim_flag,
        f.lag_length,
        f.n_beams,
        f.n_cells,
    ]);
    push16(&mut b, f.pings_per_ensemble);
    push16(&mut b, f.cell_size_cm);
    push16(&mut b, f.blank_cm);
    b.extend([
        f.profiling_mode,
        f.low_corr_threshold,
        f.code_reps,
        f.percent_good_min,
    ]);
    push16(&mut b, f.error_velocity_max_mm_s);
    b.extend(f.time_per_ping);
    b.push(f.coord_transform);
    push16(&mut b, f.heading_alignment_cdeg as u16);
    push16(&mut b, f.heading_bias_cdeg as u16);
    b.extend([f.sensor_source, f.sensors_available]);
    push16(&mut b, f.bin1_distance_cm);
    push16(&mut b, f.xmit_pulse_cm);
    b.extend(f.ref_layer);
    b.extend([f.false_target_threshold, f.spare_39]);
    push16(&mut b, f.xmit_lag_cm);
    if let Some(serial) = f.cpu_board_serial {
        b.extend(serial);
        if let Some(bw) = f.system_bandwidth {
            push16(&mut b, bw);
            if let Some(p) = f.system_power {
                b.push(p);
                if let Some(s) = f.spare_53 {
                    b.push(s);
                    if let Some(sn) = f.serial_number {
                        b.extend(sn.to_le_bytes());
                        if let Some(a) = f.beam_angle {
                            b.push(a);
                        }
                    }
                }
            }
        }
    }
    b.extend(&f.extra);
    b
}

fn variable_leader(e: &Ensemble) -> Vec<u8> {
    let v = &e.variable;
    let mut b = id_bytes(if v.second_profile {
        ids::VARIABLE_LEADER_2
    } else {
        ids::VARIABLE_LEADER
    });
    push16(&mut b, v.number_lsb);
    b.extend(v.rtc);
    b.push(v.number_msb);
    push16(&mut b, v.bit_result);
    push16(&mut b, v.sound_speed_m_s);
    push16(&mut b, v.depth_dm);
    push16(&mut b, v.heading_cdeg);
    push16(&mut b, v.pitch_cdeg as u16);
    push16(&mut b, v.roll_cdeg as u16);
    push16(&mut b, v.salinity_ppt);
    push16(&mut b, v.temperature_cdeg_c as u16);
    b.extend(v.min_preping_wait);
    b.extend([v.heading_std_deg, v.pitch_std_ddeg, v.roll_std_ddeg]);
    b.extend(v.adc);
    if let Some(esw) = v.error_status {
        b.extend(esw.to_le_bytes());
        if let Some(r) = v.reserved_46 {
            push16(&mut b, r);
            if let Some(p) = v.pressure_da_pa {
                b.extend(p.to_le_bytes());
                if let Some(pv) = v.pressure_variance_da_pa {
                    b.extend(pv.to_le_bytes());
                    if let Some(s) = v.spare_56 {
                        b.push(s);
                        if let Some(clock) = v.rtc_y2k {
                            b.extend(clock);
                        }
                    }
                }
            }
        }
    }
    b.extend(&v.extra);
    b
}
