//! Potential temperature of sea water from in-situ temperature, the one
//! conversion the TEOS-10 functions the crates use (the `gsw` crate) do
//! not provide: they take conservative temperature, which comes from
//! potential temperature (`gsw::conversions::ct_from_pt`), while a CTD
//! records in-situ temperature.
//!
//! The algorithm is UNESCO's (Fofonoff and Millard 1983, Technical Papers in
//! Marine Science 44): the adiabatic lapse rate of Bryden (1973) integrated
//! from the in-situ to the reference pressure by one fourth-order
//! Runge-Kutta step. It differs from the TEOS-10 potential temperature by
//! less than 2 mK over the oceanographic range, below a CTD's accuracy.

/// The adiabatic lapse rate, degrees Celsius (IPTS-68) per dbar, at practical
/// salinity `sp`, temperature `t68_deg_c` (IPTS-68) and pressure `p_dbar`
/// (Bryden 1973, as UNESCO 1983's `ATG`).
fn adiabatic_lapse_rate(sp: f64, t68_deg_c: f64, p_dbar: f64) -> f64 {
    let (ds, t, p) = (sp - 35.0, t68_deg_c, p_dbar);
    (((-2.1687e-16 * t + 1.8676e-14) * t - 4.6206e-13) * p
        + ((2.7759e-12 * t - 1.1351e-10) * ds
            + ((-5.4481e-14 * t + 8.733e-12) * t - 6.7795e-10) * t
            + 1.8741e-8))
        * p
        + (-4.2393e-8 * t + 1.8932e-6) * ds
        + ((6.6228e-10 * t - 6.836e-8) * t + 8.5258e-6) * t
        + 3.5803e-5
}

/// Potential temperature (ITS-90, degrees Celsius) referred to
/// `p_ref_dbar`, of water of practical salinity `sp` at in-situ temperature
/// `t90_deg_c` (ITS-90) and sea pressure `p_dbar`.
pub fn potential_temperature_deg_c(sp: f64, t90_deg_c: f64, p_dbar: f64, p_ref_dbar: f64) -> f64 {
    // UNESCO's lapse rate is in IPTS-68 (Saunders 1990: t68 = 1.00024 t90).
    const T68_PER_T90: f64 = 1.00024;
    let h = p_ref_dbar - p_dbar;
    let mut p = p_dbar;
    let t0 = t90_deg_c * T68_PER_T90;
    let mut xk = h * adiabatic_lapse_rate(sp, t0, p);
    let mut t = t0 + 0.5 * xk;
    let mut q = xk;
    p += 0.5 * h;
    xk = h * adiabatic_lapse_rate(sp, t, p);
    t += 0.292_893_22 * (xk - q);
    q = 0.585_786_44 * xk + 0.121_320_344 * q;
    xk = h * adiabatic_lapse_rate(sp, t, p);
    t += 1.707_106_781 * (xk - q);
    q = 3.414_213_562 * xk - 4.121_320_344 * q;
    p += 0.5 * h;
    xk = h * adiabatic_lapse_rate(sp, t, p);
    (t + (xk - 2.0 * q) / 6.0) / T68_PER_T90
}

#[cfg(test)]
mod tests {
    use super::*;

    // UNESCO 1983's check values (p. 45 of Technical Paper 44, IPTS-68):
    // ATG(40, 40, 10000) = 3.255976e-4 degrees per dbar and
    // THETA(40, 40, 10000, 0) = 36.89073 degrees, quoted to those digits.
    #[test]
    fn unesco_check_values() {
        let atg = adiabatic_lapse_rate(40.0, 40.0, 10_000.0);
        assert!((atg - 3.255_976e-4).abs() < 5e-11, "{atg}");
        let theta68 = potential_temperature_deg_c(40.0, 40.0 / 1.00024, 10_000.0, 0.0) * 1.00024;
        assert!((theta68 - 36.890_73).abs() < 5e-6, "{theta68}");
    }

    // At the reference pressure the potential temperature is the in-situ
    // temperature, and referring back returns the start (the step is
    // accurate to far better than a millidegree over 6000 dbar).
    #[test]
    fn identity_at_the_reference_and_round_trip() {
        assert_eq!(potential_temperature_deg_c(35.0, 2.0, 3000.0, 3000.0), 2.0);
        let theta = potential_temperature_deg_c(34.7, 1.5, 6000.0, 0.0);
        assert!(theta < 1.5 - 0.4, "{theta}");
        let back = potential_temperature_deg_c(34.7, theta, 0.0, 6000.0);
        assert!((back - 1.5).abs() < 1e-4, "{back}");
    }
}
