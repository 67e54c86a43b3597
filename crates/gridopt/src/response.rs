//! Fast evaluation of a cast's profile cells under any heading correction.
//!
//! Once editing and weights are fixed, the profile cells that the SADCP
//! comparison uses are linear in the per-ensemble rotated velocities
//! (`docs/conventions.md`, "Applying a heading change"):
//!
//! ```text
//! y(delta) = c + sum_i cos(delta_i) P_i + sin(delta_i) Q_i
//! ```
//!
//! where `i` runs over the ensembles (of both heads) that contribute, and
//! `delta_i` is the total rotation of ensemble `i`: the compass correction at
//! its measured heading plus the declination. For a correction that depends
//! only on the measured heading `H_i`, expand `cos(delta(H))` and
//! `sin(delta(H))` in Fourier series of `H`; then
//!
//! ```text
//! y = c + sum_n alpha_n CP_n + beta_n SP_n + gamma_n CQ_n + eta_n SQ_n
//! ```
//!
//! with the heading moments `CP_n = sum_i cos(n H_i) P_i`,
//! `SP_n = sum_i sin(n H_i) P_i` (likewise `CQ_n`, `SQ_n` for `Q`), computed
//! once per cast. A candidate then costs `O(N m)` instead of `O(n_ens m)`,
//! and no reprocessing at all. For the first-order sinusoid the series are
//! closed-form Jacobi-Anger expansions in Bessel functions; for any other
//! heading-only model they come from a discrete Fourier transform of the
//! model on a fine heading grid, truncated only where the dropped tail is
//! below a stated tolerance (else the direct sum is used).

/// Largest heading harmonic kept for the exact 2-D and field models.
///
/// The exact correction `asin(r sin(H + alpha))` has `sin(delta) = r sin(H +
/// alpha)` and `cos(delta) = sqrt(1 - r^2 sin^2)`, whose harmonics decay like
/// `q^n`, `q = r / (1 + sqrt(1 - r^2))`: at the fits' largest `r = 0.95`,
/// `q = 0.72` and `q^96 = 2e-14`.
pub const DEFAULT_MAX_HARMONIC: usize = 96;

/// Largest heading harmonic needed by the first-order sinusoid: at the
/// search's largest amplitude (70 degrees = 1.22 rad) `J_24(1.22) < 1e-25`.
pub const SINUSOID_MAX_HARMONIC: usize = 24;

/// Why a response could not be built.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ResponseError {
    /// Array lengths disagree.
    #[error("inconsistent response arrays: {what}")]
    Shape {
        /// Which array.
        what: &'static str,
    },
    /// A non-finite heading or coefficient.
    #[error("non-finite value in {what} at entry {index}")]
    NonFinite {
        /// Which array.
        what: &'static str,
        /// Where.
        index: usize,
    },
}

/// The linear response of a cast's compared profile cells to per-ensemble
/// rotations, reduced to heading moments.
#[derive(Clone, Debug)]
pub struct HarmonicResponse {
    n_out: usize,
    n_max: usize,
    base: Vec<f64>,
    /// `(n_max + 1) x n_out` each, row n = harmonic n.
    cp: Vec<f64>,
    sp: Vec<f64>,
    /// Empty for a rotational response ([`Self::rotational`]), whose `CQ`
    /// and `SQ` are halves of `CP` and `SP`.
    cq: Vec<f64>,
    sq: Vec<f64>,
    /// Kept for direct evaluation (3-D models, reference checks) when asked.
    entries: Option<Entries>,
}

#[derive(Clone, Debug)]
struct Entries {
    heading_rad: Vec<f64>,
    p: Vec<f64>,
    q: Vec<f64>,
}

/// Fourier series of `cos(delta(H))` and `sin(delta(H))` in the measured heading:
/// `cos delta = sum_n alpha_n cos nH + beta_n sin nH`, likewise `gamma`, `eta` for sin.
#[derive(Clone, Debug, Default)]
pub struct RotationSeries {
    /// Coefficients of `cos(nH)` in `cos(delta)`, n = 0..
    pub alpha: Vec<f64>,
    /// Coefficients of `sin(nH)` in `cos(delta)`.
    pub beta: Vec<f64>,
    /// Coefficients of `cos(nH)` in `sin(delta)`.
    pub gamma: Vec<f64>,
    /// Coefficients of `sin(nH)` in `sin(delta)`.
    pub eta: Vec<f64>,
}

impl RotationSeries {
    /// Number of harmonics (highest + 1).
    pub fn len(&self) -> usize {
        self.alpha.len()
    }

    /// Whether there are no terms.
    pub fn is_empty(&self) -> bool {
        self.alpha.is_empty()
    }

    /// The series of the first-order model `delta(H) = A sin H + B cos H + D`
    /// (`a_deg`, `b_deg` per the interchange spec, `d_deg` a constant such as
    /// the declination), exact to `tol` in each coefficient, via Jacobi-Anger:
    /// with `R = hypot(A, B)`, `phi = atan2(B, A)`, `theta = H + phi`,
    /// `cos(R sin theta) = J0(R) + 2 sum_{k>=1} J_2k(R) cos(2k theta)` and
    /// `sin(R sin theta) = 2 sum_{k>=0} J_2k+1(R) sin((2k+1) theta)`.
    pub fn sinusoid(a_deg: f64, b_deg: f64, d_deg: f64, tol: f64) -> Self {
        let mut s = RotationSeries::default();
        s.set_sinusoid(a_deg, b_deg, d_deg, tol, &mut Vec::new());
        s
    }

    /// [`Self::sinusoid`] into `self`, reusing its storage and `bessel`
    /// scratch, so that a search allocates nothing per candidate.
    pub fn set_sinusoid(
        &mut self,
        a_deg: f64,
        b_deg: f64,
        d_deg: f64,
        tol: f64,
        bessel: &mut Vec<f64>,
    ) {
        let (r, phi) = polar(a_deg, b_deg);
        bessel_j_into(r, tol, bessel);
        self.set_sinusoid_parts(bessel, phi.sin_cos(), d_deg);
    }

    /// [`Self::set_sinusoid`] from the declination-free part `basis` of
    /// (A, B), computed once for every cast that takes the same (A, B): the
    /// same series bit for bit.
    pub fn set_from_basis(&mut self, basis: &SinusoidBasis, d_deg: f64) {
        self.set_sinusoid_parts(&basis.bessel, basis.phi_sin_cos, d_deg);
    }

    /// The series from `J_n(R)` (`bessel`), `(sin phi, cos phi)` and the
    /// constant rotation `d_deg`.
    fn set_sinusoid_parts(&mut self, bessel: &[f64], (s1, c1): (f64, f64), d_deg: f64) {
        let (sd, cd) = d_deg.to_radians().sin_cos();
        for v in [
            &mut self.alpha,
            &mut self.beta,
            &mut self.gamma,
            &mut self.eta,
        ] {
            v.clear();
        }
        // cos(n phi), sin(n phi) by the angle-addition recurrence (one
        // sin_cos per candidate instead of one per harmonic; the rounding
        // grows like n * 1e-16, far below the tolerances used).
        let (mut cnp, mut snp) = (1.0, 0.0);
        for (n, &jn) in bessel.iter().enumerate() {
            if n > 0 {
                (cnp, snp) = (cnp * c1 - snp * s1, snp * c1 + cnp * s1);
            }
            // Coefficient of cos(n theta) in cos(R sin theta), of sin(n theta) in sin(R sin theta).
            let (c_n, s_n) = match n {
                0 => (jn, 0.0),
                _ if n % 2 == 0 => (2.0 * jn, 0.0),
                _ => (0.0, 2.0 * jn),
            };
            // cos(n theta) = cos(n phi) cos(nH) - sin(n phi) sin(nH)
            // sin(n theta) = sin(n phi) cos(nH) + cos(n phi) sin(nH)
            self.alpha.push(cd * c_n * cnp - sd * s_n * snp);
            self.beta.push(-cd * c_n * snp - sd * s_n * cnp);
            self.gamma.push(sd * c_n * cnp + cd * s_n * snp);
            self.eta.push(-sd * c_n * snp + cd * s_n * cnp);
        }
    }

    /// The series of any heading-only rotation `delta_deg(H_meas_deg)`
    /// (degrees in, degrees out), from its values on `n_grid` uniform headings
    /// (rounded up to a power of two of at least `4 (max_harmonic + 1)`) by
    /// one complex FFT of `exp(i delta)`: the trapezoid rule, spectrally
    /// accurate for smooth periodic functions.
    ///
    /// Returns `None` when harmonics above `max_harmonic` are not negligible:
    /// the sum of the moduli of the coefficients between `max_harmonic` and
    /// the Nyquist harmonic exceeds `tol` (the caller then evaluates directly).
    /// Trailing harmonics whose moduli sum (with that tail) to less than `tol`
    /// are dropped.
    pub fn from_fn(
        delta_deg: impl Fn(f64) -> f64,
        max_harmonic: usize,
        n_grid: usize,
        tol: f64,
    ) -> Option<Self> {
        let m = grid_size(max_harmonic, n_grid);
        let z: Vec<(f64, f64)> = (0..m)
            .map(|j| {
                let (s, c) = delta_deg(360.0 * j as f64 / m as f64)
                    .to_radians()
                    .sin_cos();
                (c, s)
            })
            .collect();
        Self::from_samples(z, max_harmonic, tol)
    }

    /// The series of the exact 2-D correction `delta = asin(r sin(H +
    /// alpha))` ([`ladcp_compass::Planar`]), as [`Self::from_fn`] of it on
    /// its default grid, but sampled as `sin(delta) = r sin(H + alpha)`,
    /// `cos(delta) = sqrt(1 - sin^2 delta)` with the grid's `sin H`,
    /// `cos H` from a table: no `asin` and no `sin_cos` per sample (the
    /// samples then differ from [`Self::from_fn`]'s in the last bits only).
    /// `None` as [`Self::from_fn`]; the caller checks `0 <= r < 1`.
    pub fn planar(r: f64, alpha_deg: f64, max_harmonic: usize, tol: f64) -> Option<Self> {
        let m = grid_size(max_harmonic, 0);
        let (sa, ca) = alpha_deg.to_radians().sin_cos();
        let sample = |(sh, ch): (f64, f64)| {
            let s = r * (sh * ca + ch * sa);
            ((1.0 - s * s).sqrt(), s)
        };
        let z: Vec<(f64, f64)> = match unit_circle(m) {
            Some(table) => table.copied().map(sample).collect(),
            None => (0..m)
                .map(|j| sample((std::f64::consts::TAU * j as f64 / m as f64).sin_cos()))
                .collect(),
        };
        Self::from_samples(z, max_harmonic, tol)
    }

    /// [`Self::from_fn`] from the samples `(cos delta, sin delta)` on `m`
    /// uniform headings (`m` a power of two).
    fn from_samples(mut z: Vec<(f64, f64)>, max_harmonic: usize, tol: f64) -> Option<Self> {
        let m = z.len();
        fft_forward(&mut z);
        // Z_n = C_n + i S_n with C, S the DFTs of cos(delta), sin(delta);
        // real signals: C_n = (Z_n + conj(Z_{m-n})) / 2, S_n = (Z_n - conj(Z_{m-n})) / 2i.
        // cos(delta) = sum a_n cos nH + b_n sin nH with a_n = 2 Re C_n / m,
        // b_n = -2 Im C_n / m (n >= 1), a_0 = Re C_0 / m.
        let coef = |n: usize| -> (f64, f64, f64, f64) {
            let (zr, zi) = z[n];
            let (wr, wi) = z[(m - n) % m];
            let (cr, ci) = ((zr + wr) / 2.0, (zi - wi) / 2.0);
            let (sr, si) = ((zi + wi) / 2.0, -(zr - wr) / 2.0);
            let k = if n == 0 { 1.0 } else { 2.0 } / m as f64;
            (k * cr, -k * ci, k * sr, -k * si)
        };
        let mag = |(a, b, c, d): (f64, f64, f64, f64)| a.abs() + b.abs() + c.abs() + d.abs();
        let tail: f64 = ((max_harmonic + 1)..m / 2).map(|n| mag(coef(n))).sum();
        if tail > tol {
            return None;
        }
        let mut keep = max_harmonic + 1;
        let mut dropped = tail;
        while keep > 1 && dropped + mag(coef(keep - 1)) <= tol {
            dropped += mag(coef(keep - 1));
            keep -= 1;
        }
        let mut out = RotationSeries::default();
        for n in 0..keep {
            let (a, b, g, e) = coef(n);
            out.alpha.push(a);
            out.beta.push(b);
            out.gamma.push(g);
            out.eta.push(e);
        }
        Some(out)
    }

    /// The series of `delta(H) + d_deg` from that of `delta(H)`: a constant
    /// added rotation (such as the declination) mixes the cos and sin series.
    pub fn rotated(&self, d_deg: f64) -> Self {
        let (sd, cd) = d_deg.to_radians().sin_cos();
        let mix = |x: &[f64], y: &[f64], sx: f64, sy: f64| -> Vec<f64> {
            x.iter().zip(y).map(|(a, b)| sx * a + sy * b).collect()
        };
        RotationSeries {
            alpha: mix(&self.alpha, &self.gamma, cd, -sd),
            beta: mix(&self.beta, &self.eta, cd, -sd),
            gamma: mix(&self.alpha, &self.gamma, sd, cd),
            eta: mix(&self.beta, &self.eta, sd, cd),
        }
    }
}

/// The heading grid of [`RotationSeries::from_fn`]: `n_grid` rounded up to
/// a power of two of at least `4 (max_harmonic + 1)`.
fn grid_size(max_harmonic: usize, n_grid: usize) -> usize {
    n_grid.max(4 * (max_harmonic + 1)).next_power_of_two()
}

/// Largest grid [`unit_circle`] tabulates: that of [`DEFAULT_MAX_HARMONIC`].
const TABLE_SIZE: usize = 512;

/// `(sin H_j, cos H_j)` of the `m` uniform headings `H_j = 2 pi j / m`, for
/// `m` a power of two up to [`TABLE_SIZE`] (else `None`): every `TABLE_SIZE / m`-th
/// entry of one table computed once.
fn unit_circle(m: usize) -> Option<impl Iterator<Item = &'static (f64, f64)>> {
    static TABLE: std::sync::OnceLock<Vec<(f64, f64)>> = std::sync::OnceLock::new();
    if m == 0 || m > TABLE_SIZE || !m.is_power_of_two() {
        return None;
    }
    let table = TABLE.get_or_init(|| {
        (0..TABLE_SIZE)
            .map(|j| (std::f64::consts::TAU * j as f64 / TABLE_SIZE as f64).sin_cos())
            .collect()
    });
    Some(table.iter().step_by(TABLE_SIZE / m))
}

/// `R = hypot(A, B)` in radians and `phi = atan2(B, A)` of the first-order
/// model (`RotationSeries::sinusoid`).
fn polar(a_deg: f64, b_deg: f64) -> (f64, f64) {
    (
        a_deg.to_radians().hypot(b_deg.to_radians()),
        b_deg.atan2(a_deg),
    )
}

/// The part of the first-order series at (A, B) that does not depend on
/// the constant rotation (the declination): `J_n(R)` to the tolerance and
/// `(sin phi, cos phi)`. A grid search computes it once per grid point for
/// every cast ([`RotationSeries::set_from_basis`]).
#[derive(Clone, Debug, Default)]
pub struct SinusoidBasis {
    bessel: Vec<f64>,
    phi_sin_cos: (f64, f64),
}

impl SinusoidBasis {
    /// The basis at (`a_deg`, `b_deg`), Bessel functions to `tol`.
    pub fn new(a_deg: f64, b_deg: f64, tol: f64) -> Self {
        let (r, phi) = polar(a_deg, b_deg);
        let mut bessel = Vec::new();
        bessel_j_into(r, tol, &mut bessel);
        SinusoidBasis {
            bessel,
            phi_sin_cos: phi.sin_cos(),
        }
    }
}

/// Largest FFT whose twiddle factors [`twiddles`] tabulates.
const TWIDDLES: usize = 1024;

/// `sin_cos(-2 pi j / TWIDDLES)`, `j < TWIDDLES / 2`, computed once, for an
/// FFT of `m <= TWIDDLES` points (else `None`). The stage of length `len`
/// takes entry `k TWIDDLES / len` for its twiddle `k`: its angle `(-2 pi /
/// len) k` is the same product as `(-2 pi / TWIDDLES) (k TWIDDLES / len)`
/// up to powers of two, so the same double, and the FFT the same bit for
/// bit as with each twiddle computed in place.
fn twiddles(m: usize) -> Option<&'static [(f64, f64)]> {
    static TABLE: std::sync::OnceLock<Vec<(f64, f64)>> = std::sync::OnceLock::new();
    (m <= TWIDDLES).then(|| {
        TABLE
            .get_or_init(|| {
                let ang = -std::f64::consts::TAU / TWIDDLES as f64;
                (0..TWIDDLES / 2)
                    .map(|j| (ang * j as f64).sin_cos())
                    .collect()
            })
            .as_slice()
    })
}

/// In-place radix-2 decimation-in-time FFT, `X_n = sum_j x_j exp(-2 pi i n j / m)`,
/// for `m` a power of two.
fn fft_forward(x: &mut [(f64, f64)]) {
    struct Fft<'a>(&'a mut [(f64, f64)]);
    impl pulp::WithSimd for Fft<'_> {
        type Output = ();
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, _: S) {
            fft_forward_in(self.0)
        }
    }
    crate::simd::vectorized(Fft(x))
}

/// [`fft_forward`]'s body (inlined into each instruction set's copy).
#[inline(always)]
fn fft_forward_in(x: &mut [(f64, f64)]) {
    let m = x.len();
    let mut j = 0;
    for i in 1..m {
        let mut bit = m >> 1;
        while j & bit != 0 {
            j ^= bit;
            bit >>= 1;
        }
        j |= bit;
        if i < j {
            x.swap(i, j);
        }
    }
    let table = twiddles(m);
    let mut len = 2;
    while len <= m {
        let ang = -std::f64::consts::TAU / len as f64;
        // Each twiddle once per stage (not once per butterfly): the
        // butterflies of a stage are independent, so the order is free.
        for k in 0..len / 2 {
            let (ws, wc) = match table {
                Some(t) => t[k * (TWIDDLES / len)],
                None => (ang * k as f64).sin_cos(),
            };
            for start in (0..m).step_by(len) {
                let (ar, ai) = x[start + k];
                let (br, bi) = x[start + k + len / 2];
                let (tr, ti) = (br * wc - bi * ws, br * ws + bi * wc);
                x[start + k] = (ar + tr, ai + ti);
                x[start + k + len / 2] = (ar - tr, ai - ti);
            }
        }
        len <<= 1;
    }
}

/// `J_0(x) .. J_N(x)` for `0 <= x <= 3`, by the power series, stopping at the
/// first `N` with `|J_N(x)| < tol` (and at least `J_0`).
///
/// The series `J_n(x) = sum_k (-1)^k (x/2)^(2k+n) / (k! (n+k)!)` converges
/// fast for these arguments with no cancellation worth mentioning (its
/// largest term is at most `e^(x^2/4)` times the sum, 9.5 at x = 3).
#[cfg(test)]
fn bessel_j_upto(x: f64, tol: f64) -> Vec<f64> {
    let mut out = Vec::new();
    bessel_j_into(x, tol, &mut out);
    out
}

/// `J_0(x) .. J_N(x)` into a reused vector (the tests' `bessel_j_upto`).
pub(crate) fn bessel_j_into(x: f64, tol: f64, out: &mut Vec<f64>) {
    out.clear();
    let half = 0.5 * x.abs();
    let mut lead = 1.0; // (x/2)^n / n!
    for n in 0..64 {
        if n > 0 {
            lead *= half / n as f64;
        }
        let mut term = lead;
        let mut sum = lead;
        for k in 1..60 {
            term *= -half * half / (k as f64 * (n + k) as f64);
            sum += term;
            if term.abs() < 1e-18 * sum.abs().max(1e-300) {
                break;
            }
        }
        // J_{-n}(x) = (-1)^n J_n(x): for negative x the odd orders flip sign.
        out.push(if x < 0.0 && n % 2 == 1 { -sum } else { sum });
        if n > 0 && sum.abs() < tol && lead < tol {
            break;
        }
    }
}

/// A cast's linear response to per-entry rotations before its reduction to
/// heading moments: `y(delta) = base + sum_i cos(delta_i) P_i + sin(delta_i)
/// Q_i` (the module documentation), with one entry per contributing
/// ensemble and head.
#[derive(Debug, Clone, Copy)]
pub struct EntryResponse<'a> {
    /// Measured heading of each entry, degrees clockwise from north.
    pub heading_deg: &'a [f64],
    /// `P_i`, `n_entries x n_out` row-major.
    pub p: &'a [f64],
    /// `Q_i`, `n_entries x n_out` row-major.
    pub q: &'a [f64],
    /// The constant `c`, `n_out` values.
    pub base: &'a [f64],
}

/// The first value of the named inputs that is not finite, as an error.
fn all_finite(named: &[(&'static str, &[f64])]) -> Result<(), ResponseError> {
    for &(what, vals) in named {
        if let Some(index) = vals.iter().position(|v| !v.is_finite()) {
            return Err(ResponseError::NonFinite { what, index });
        }
    }
    Ok(())
}

impl HarmonicResponse {
    /// Reduce a linear response to heading moments up to `n_max`. With
    /// `keep_entries`, the entries are kept for [`Self::evaluate_direct`].
    pub fn new(
        response: &EntryResponse<'_>,
        n_max: usize,
        keep_entries: bool,
    ) -> Result<Self, ResponseError> {
        let EntryResponse {
            heading_deg,
            p,
            q,
            base,
        } = *response;
        let n_out = base.len();
        let n_ent = heading_deg.len();
        if p.len() != n_ent * n_out {
            return Err(ResponseError::Shape { what: "p" });
        }
        if q.len() != n_ent * n_out {
            return Err(ResponseError::Shape { what: "q" });
        }
        all_finite(&[
            ("heading_deg", heading_deg),
            ("p", p),
            ("q", q),
            ("base", base),
        ])?;
        let [cp, sp, cq, sq] = moments(heading_deg, p, Some(q), n_out, n_max);
        Ok(HarmonicResponse {
            n_out,
            n_max,
            base: base.to_vec(),
            cp,
            sp,
            cq,
            sq,
            entries: keep_entries.then(|| Entries {
                heading_rad: heading_deg.iter().map(|h| h.to_radians()).collect(),
                p: p.to_vec(),
                q: q.to_vec(),
            }),
        })
    }

    /// [`Self::new`] for a response of rotation form, that of
    /// `ladcp-shear`'s heading response: `n_out = 2 K` (`u` of `K` cells,
    /// then `v`), `P_i = [a_i; b_i]` given (`p`), and `Q_i = [b_i; -a_i]`
    /// implied (a rotation by `delta` turns `(u, v)` into `(cos u + sin v,
    /// cos v - sin u)`). Then `CQ` and `SQ` are halves of `CP` and `SP`
    /// (`CQ = [CP_v; -CP_u]`): half the moments are computed and held, and
    /// [`Self::evaluate`] gives the same `y` bit for bit as [`Self::new`]
    /// with that `q` (a negated sum is the sum of the negated terms, and
    /// `x + (-y)` is `x - y`, in floating point). No entries are kept.
    pub fn rotational(
        heading_deg: &[f64],
        p: &[f64],
        base: &[f64],
        n_max: usize,
    ) -> Result<Self, ResponseError> {
        let n_out = base.len();
        if !n_out.is_multiple_of(2) {
            return Err(ResponseError::Shape { what: "base" });
        }
        if p.len() != heading_deg.len() * n_out {
            return Err(ResponseError::Shape { what: "p" });
        }
        all_finite(&[("heading_deg", heading_deg), ("p", p), ("base", base)])?;
        let [cp, sp, cq, sq] = moments(heading_deg, p, None, n_out, n_max);
        Ok(HarmonicResponse {
            n_out,
            n_max,
            base: base.to_vec(),
            cp,
            sp,
            cq,
            sq,
            entries: None,
        })
    }

    /// Number of output cells (length of `y`).
    pub fn n_out(&self) -> usize {
        self.n_out
    }

    /// Highest harmonic held.
    pub fn max_harmonic(&self) -> usize {
        self.n_max
    }

    /// The heading-independent part `c`.
    pub fn base(&self) -> &[f64] {
        &self.base
    }

    /// `y` for a heading-only rotation given by its Fourier series; harmonics
    /// above [`Self::max_harmonic`] are ignored (build the series with at most
    /// that many). Does not allocate.
    pub fn evaluate(&self, series: &RotationSeries, out: &mut [f64]) {
        struct Evaluate<'a>(&'a HarmonicResponse, &'a RotationSeries, &'a mut [f64]);
        impl pulp::WithSimd for Evaluate<'_> {
            type Output = ();
            #[inline(always)]
            fn with_simd<S: pulp::Simd>(self, _: S) {
                self.0.evaluate_in(self.1, self.2)
            }
        }
        crate::simd::vectorized(Evaluate(self, series, out))
    }

    /// [`Self::evaluate`]'s body (inlined into each instruction set's copy).
    #[inline(always)]
    fn evaluate_in(&self, series: &RotationSeries, out: &mut [f64]) {
        let m = self.n_out;
        out[..m].copy_from_slice(&self.base);
        for n in 0..series.len().min(self.n_max + 1) {
            let row = n * m..(n + 1) * m;
            let (a, b, g, e) = (
                series.alpha[n],
                series.beta[n],
                series.gamma[n],
                series.eta[n],
            );
            let (cp, sp) = (&self.cp[row.clone()], &self.sp[row.clone()]);
            if self.cq.is_empty() {
                // Rotational: CQ = [CP_v; -CP_u], SQ = [SP_v; -SP_u].
                let h = m / 2;
                let (out_u, out_v) = out[..m].split_at_mut(h);
                let (cu, cv) = cp.split_at(h);
                let (su, sv) = sp.split_at(h);
                for k in 0..h {
                    out_u[k] += a * cu[k] + b * su[k] + g * cv[k] + e * sv[k];
                    out_v[k] += a * cv[k] + b * sv[k] - g * cu[k] - e * su[k];
                }
                continue;
            }
            let (cq, sq) = (&self.cq[row.clone()], &self.sq[row]);
            for k in 0..m {
                out[k] += a * cp[k] + b * sp[k] + g * cq[k] + e * sq[k];
            }
        }
    }

    /// `y` by the direct sum over entries, for per-ensemble rotations that
    /// need not depend on heading alone. `delta_rad(i, heading_rad)` gives the
    /// rotation of entry `i`. `None` unless built with `keep_entries`.
    pub fn evaluate_direct(
        &self,
        delta_rad: impl Fn(usize, f64) -> f64,
        out: &mut [f64],
    ) -> Option<()> {
        let e = self.entries.as_ref()?;
        let m = self.n_out;
        out[..m].copy_from_slice(&self.base);
        for (i, &h) in e.heading_rad.iter().enumerate() {
            let (s, c) = delta_rad(i, h).sin_cos();
            let pi = &e.p[i * m..(i + 1) * m];
            let qi = &e.q[i * m..(i + 1) * m];
            for k in 0..m {
                out[k] += c * pi[k] + s * qi[k];
            }
        }
        Some(())
    }
}

/// The heading moments `[CP, SP, CQ, SQ]` of entries `p` (and `q`; `None`:
/// `CQ`, `SQ` left empty), `(n_max + 1) x n_out` each.
fn moments(
    heading_deg: &[f64],
    p: &[f64],
    q: Option<&[f64]>,
    n_out: usize,
    n_max: usize,
) -> [Vec<f64>; 4] {
    struct Moments<'a>(&'a [f64], &'a [f64], Option<&'a [f64]>, usize, usize);
    impl pulp::WithSimd for Moments<'_> {
        type Output = [Vec<f64>; 4];
        #[inline(always)]
        fn with_simd<S: pulp::Simd>(self, _: S) -> [Vec<f64>; 4] {
            moments_in(self.0, self.1, self.2, self.3, self.4)
        }
    }
    crate::simd::vectorized(Moments(heading_deg, p, q, n_out, n_max))
}

/// [`moments`]' body (inlined into each instruction set's copy).
#[inline(always)]
fn moments_in(
    heading_deg: &[f64],
    p: &[f64],
    q: Option<&[f64]>,
    n_out: usize,
    n_max: usize,
) -> [Vec<f64>; 4] {
    let n_ent = heading_deg.len();
    let rows = n_max + 1;
    let size = |with: bool| if with { rows * n_out } else { 0 };
    let (mut cp, mut sp) = (vec![0.0; rows * n_out], vec![0.0; rows * n_out]);
    let (mut cq, mut sq) = (vec![0.0; size(q.is_some())], vec![0.0; size(q.is_some())]);
    // Entries in blocks: the block's cos(nH), sin(nH) first, then each
    // harmonic's rows take the block's entries in order, a few cells at a
    // time in registers. Every moment is still summed over the entries in
    // their order, so the result is the same bit for bit as entry by entry,
    // with the rows no longer streamed through the cache once per entry.
    const BLOCK: usize = 32;
    let mut cs = vec![(0.0, 0.0); BLOCK * rows];
    for start in (0..n_ent).step_by(BLOCK) {
        let block = start..(start + BLOCK).min(n_ent);
        for (b, h) in heading_deg[block.clone()].iter().enumerate() {
            let (s1, c1) = h.to_radians().sin_cos();
            // cos(nH), sin(nH) by the angle-addition recurrence; the
            // rounding error grows like n * 1e-16, far below the
            // tolerances used.
            let cs = &mut cs[b * rows..(b + 1) * rows];
            cs[0] = (1.0, 0.0);
            for n in 1..rows {
                let (c, s) = cs[n - 1];
                cs[n] = (c * c1 - s * s1, s * c1 + c * s1);
            }
        }
        for n in 0..rows {
            let row = n * n_out..(n + 1) * n_out;
            let cs_n = |b: usize| cs[b * rows + n];
            accumulate(
                [&mut cp[row.clone()], &mut sp[row.clone()]],
                block.clone(),
                cs_n,
                p,
                n_out,
            );
            if let Some(q) = q {
                accumulate(
                    [&mut cq[row.clone()], &mut sq[row]],
                    block.clone(),
                    cs_n,
                    q,
                    n_out,
                );
            }
        }
    }
    [cp, sp, cq, sq]
}

/// Cells per register tile of [`accumulate`].
const TILE: usize = 8;

/// One harmonic's two moment rows `[cx, sx]` of the entries `x` plus
/// those of `block` (`cs(b)`: the `(cos nH, sin nH)` of the block's entry
/// `b`): `cx += c X_i`, `sx += s X_i`, entry after entry. The rows are
/// taken `TILE` cells at a time and held in registers through the block
/// (the same additions in the same order as one entry at a time).
#[inline(always)]
fn accumulate(
    [cx, sx]: [&mut [f64]; 2],
    block: std::ops::Range<usize>,
    cs: impl Fn(usize) -> (f64, f64),
    x: &[f64],
    n_out: usize,
) {
    let whole = n_out / TILE * TILE;
    for k0 in (0..whole).step_by(TILE) {
        let tile = k0..k0 + TILE;
        let load = |r: &[f64]| -> [f64; TILE] { r[tile.clone()].try_into().expect("tile") };
        let (mut ac, mut as_) = (load(cx), load(sx));
        for (b, i) in block.clone().enumerate() {
            let (c, s) = cs(b);
            let xi = &x[i * n_out + k0..i * n_out + k0 + TILE];
            for j in 0..TILE {
                ac[j] += c * xi[j];
                as_[j] += s * xi[j];
            }
        }
        cx[tile.clone()].copy_from_slice(&ac);
        sx[tile].copy_from_slice(&as_);
    }
    for (b, i) in block.enumerate() {
        let (c, s) = cs(b);
        for k in whole..n_out {
            let xi = x[i * n_out + k];
            cx[k] += c * xi;
            sx[k] += s * xi;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entries<'a>(
        heading_deg: &'a [f64],
        p: &'a [f64],
        q: &'a [f64],
        base: &'a [f64],
    ) -> EntryResponse<'a> {
        EntryResponse {
            heading_deg,
            p,
            q,
            base,
        }
    }

    /// Reference J_n(x) by Bessel's integral `(1/pi) int_0^pi cos(n t - x sin t) dt`,
    /// trapezoid on 2000 points (spectrally accurate: periodic integrand).
    fn bessel_integral(n: usize, x: f64) -> f64 {
        let m = 4000;
        (0..m)
            .map(|j| {
                let t = std::f64::consts::TAU * j as f64 / m as f64;
                (n as f64 * t - x * t.sin()).cos()
            })
            .sum::<f64>()
            / m as f64
    }

    #[test]
    fn bessel_matches_integral_and_tables() {
        // Abramowitz & Stegun table 9.1: J0(1) = 0.7651976866, J1(1) = 0.4400505857.
        let j = bessel_j_upto(1.0, 1e-16);
        assert!((j[0] - 0.765_197_686_557_966_6).abs() < 1e-15);
        assert!((j[1] - 0.440_050_585_744_933_5).abs() < 1e-15);
        for &x in &[0.0, 0.3, 1.2217, 2.0, -0.9] {
            let j = bessel_j_upto(x, 1e-15);
            for (n, jn) in j.iter().enumerate() {
                assert!((jn - bessel_integral(n, x)).abs() < 1e-13, "J_{n}({x})");
            }
            // Truncation claim: the first dropped order is below tol.
            assert!(bessel_integral(j.len(), x).abs() < 1e-15);
        }
    }

    /// The Jacobi-Anger series reproduce cos and sin of the sinusoid at any heading.
    #[test]
    fn sinusoid_series_is_exact() {
        for &(a, b, d) in &[
            (10.0, -25.0, 0.0),
            (-49.5, 49.5, -17.3),
            (0.0, 0.0, 5.0),
            (70.0, 0.0, 0.0),
        ] {
            let s = RotationSeries::sinusoid(a, b, d, 1e-15);
            for k in 0..73 {
                let h = (k as f64 * 5.0 + 0.37_f64).to_radians();
                let delta = (a * h.sin() + b * h.cos() + d).to_radians();
                let (mut c, mut sn) = (0.0, 0.0);
                for n in 0..s.len() {
                    let (snh, cnh) = (n as f64 * h).sin_cos();
                    c += s.alpha[n] * cnh + s.beta[n] * snh;
                    sn += s.gamma[n] * cnh + s.eta[n] * snh;
                }
                assert!((c - delta.cos()).abs() < 1e-13, "cos at {a} {b} {d} {k}");
                assert!((sn - delta.sin()).abs() < 1e-13, "sin at {a} {b} {d} {k}");
            }
        }
    }

    /// The series from a basis is the series, bit for bit.
    #[test]
    fn series_from_a_basis_is_the_series() {
        for &(a, b, d) in &[(10.0, -25.0, 0.0), (-49.5, 49.5, -17.3), (0.0, 0.0, 5.0)] {
            let direct = RotationSeries::sinusoid(a, b, d, 1e-12);
            let mut s = RotationSeries::default();
            s.set_from_basis(&SinusoidBasis::new(a, b, 1e-12), d);
            assert_eq!(
                (&s.alpha, &s.beta, &s.gamma, &s.eta),
                (&direct.alpha, &direct.beta, &direct.gamma, &direct.eta)
            );
        }
    }

    #[test]
    fn dft_series_equals_closed_form_for_the_sinusoid() {
        let (a, b, d) = (31.0, -12.0, 3.5);
        let closed = RotationSeries::sinusoid(a, b, d, 1e-16);
        let dft = RotationSeries::from_fn(
            |h: f64| a * h.to_radians().sin() + b * h.to_radians().cos() + d,
            64,
            512,
            1e-13,
        )
        .unwrap();
        for n in 0..closed.len().min(dft.len()) {
            assert!((closed.alpha[n] - dft.alpha[n]).abs() < 1e-13);
            assert!((closed.eta[n] - dft.eta[n]).abs() < 1e-13);
        }
        // A function with a kink has a slowly decaying spectrum: refused.
        assert!(RotationSeries::from_fn(|h| (h - 180.0).abs() / 10.0, 16, 512, 1e-9).is_none());
    }

    #[test]
    fn rotated_series_adds_a_constant() {
        let base = RotationSeries::sinusoid(20.0, 5.0, 0.0, 1e-15);
        let direct = RotationSeries::sinusoid(20.0, 5.0, -12.5, 1e-15);
        let rot = base.rotated(-12.5);
        for n in 0..base.len() {
            assert!((rot.alpha[n] - direct.alpha[n]).abs() < 1e-15);
            assert!((rot.beta[n] - direct.beta[n]).abs() < 1e-15);
            assert!((rot.gamma[n] - direct.gamma[n]).abs() < 1e-15);
            assert!((rot.eta[n] - direct.eta[n]).abs() < 1e-15);
        }
    }

    /// The exact 2-D correction `asin(r sin(H + alpha))` has `sin(delta) = r sin(H + alpha)`:
    /// a pure first harmonic, which the DFT must find to rounding.
    #[test]
    fn dft_of_the_exact_model() {
        let (r, alpha) = (0.8_f64, 35.0_f64);
        let s = RotationSeries::from_fn(
            |h: f64| (r * (h + alpha).to_radians().sin()).asin().to_degrees(),
            256,
            1024,
            1e-12,
        )
        .unwrap();
        assert!((s.gamma[1] - r * alpha.to_radians().sin()).abs() < 1e-13);
        assert!((s.eta[1] - r * alpha.to_radians().cos()).abs() < 1e-13);
        for n in 2..s.len() {
            assert!(s.gamma[n].abs() + s.eta[n].abs() < 1e-13, "harmonic {n}");
        }
        // cos(delta) = sqrt(1 - r^2 sin^2): only even harmonics, decaying like
        // q^n with q = r / (1 + sqrt(1 - r^2)) = 0.5; so fewer than 60 kept.
        assert!(s.len() < 60, "{}", s.len());
        assert!(s.alpha[1].abs() + s.alpha[3].abs() < 1e-13);
    }

    /// The tabulated planar series is the DFT of the exact 2-D correction:
    /// the same harmonics kept and every coefficient within 1e-14 of
    /// `from_fn` of `asin(r sin(H + alpha))` (the samples differ in their
    /// last bits; a coefficient is a mean of `m` of them), on both the
    /// tabulated grids and one beyond the table.
    #[test]
    fn planar_series_equals_the_dft_of_the_correction() {
        for (r, alpha, n_max) in [
            (0.02, 0.0, 16),
            (0.3, 77.0, 31),
            (0.85, 250.0, 96),
            (0.93, -40.0, 96),
            (0.6, 123.0, 200),
        ] {
            let exact = |h: f64| (r * (h + alpha).to_radians().sin()).asin().to_degrees();
            let dft = RotationSeries::from_fn(exact, n_max, 0, 1e-12).unwrap();
            let tab = RotationSeries::planar(r, alpha, n_max, 1e-12).unwrap();
            assert_eq!(dft.len(), tab.len(), "r {r} alpha {alpha}");
            for (x, y) in [
                (&dft.alpha, &tab.alpha),
                (&dft.beta, &tab.beta),
                (&dft.gamma, &tab.gamma),
                (&dft.eta, &tab.eta),
            ] {
                for (n, (x, y)) in x.iter().zip(y).enumerate() {
                    assert!((x - y).abs() < 1e-14, "r {r} alpha {alpha} n {n}: {x} {y}");
                }
            }
            // sin(delta) = r sin(H + alpha): one harmonic.
            assert!((tab.gamma[1] - r * alpha.to_radians().sin()).abs() < 1e-14);
            assert!((tab.eta[1] - r * alpha.to_radians().cos()).abs() < 1e-14);
        }
        // Too few harmonics for r = 0.93: refused, as from_fn refuses.
        assert!(RotationSeries::planar(0.93, 10.0, 16, 1e-12).is_none());
    }

    /// The tabulated twiddles are the ones computed in place, bit for bit.
    #[test]
    fn tabulated_twiddles_are_exact() {
        let t = twiddles(TWIDDLES).unwrap();
        let mut len = 2;
        while len <= TWIDDLES {
            let ang = -std::f64::consts::TAU / len as f64;
            for k in 0..len / 2 {
                assert_eq!(
                    t[k * (TWIDDLES / len)],
                    (ang * k as f64).sin_cos(),
                    "{len} {k}"
                );
            }
            len <<= 1;
        }
        assert!(twiddles(2 * TWIDDLES).is_none());
    }

    /// Moments evaluation equals the direct sum on random entries.
    #[test]
    fn moments_equal_direct_sum() {
        let n_ent = 300;
        let n_out = 7;
        let mut state = 12345u64;
        let mut rnd = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let heading: Vec<f64> = (0..n_ent).map(|_| (rnd() + 0.5) * 360.0).collect();
        let p: Vec<f64> = (0..n_ent * n_out).map(|_| rnd() * 0.01).collect();
        let q: Vec<f64> = (0..n_ent * n_out).map(|_| rnd() * 0.01).collect();
        let base: Vec<f64> = (0..n_out).map(|_| rnd()).collect();
        let r = HarmonicResponse::new(&entries(&heading, &p, &q, &base), 32, true).unwrap();
        let (a, b, d) = (-45.0, 52.0, -14.0);
        let series = RotationSeries::sinusoid(a, b, d, 1e-15);
        let mut fast = vec![0.0; n_out];
        let mut slow = vec![0.0; n_out];
        r.evaluate(&series, &mut fast);
        r.evaluate_direct(
            |_, h| (a * h.sin() + b * h.cos() + d).to_radians(),
            &mut slow,
        )
        .unwrap();
        for k in 0..n_out {
            assert!(
                (fast[k] - slow[k]).abs() < 1e-12,
                "{k}: {} {}",
                fast[k],
                slow[k]
            );
        }
    }

    /// The rotational response is the general one with `Q_i = [b_i; -a_i]`,
    /// bit for bit, in its moments' evaluation (on an odd number of cells
    /// per half, so that the register tiles leave a remainder).
    #[test]
    fn rotational_equals_general_bit_for_bit() {
        let (n_ent, half) = (77, 11);
        let mut state = 99u64;
        let mut rnd = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let heading: Vec<f64> = (0..n_ent).map(|_| (rnd() + 0.5) * 360.0).collect();
        let p: Vec<f64> = (0..n_ent * 2 * half).map(|_| rnd()).collect();
        let q: Vec<f64> = p
            .chunks(2 * half)
            .flat_map(|e| {
                let (a, b) = e.split_at(half);
                b.iter()
                    .copied()
                    .chain(a.iter().map(|x| -x))
                    .collect::<Vec<_>>()
            })
            .collect();
        let base: Vec<f64> = (0..2 * half).map(|_| rnd()).collect();
        let general = HarmonicResponse::new(&entries(&heading, &p, &q, &base), 40, false).unwrap();
        let rot = HarmonicResponse::rotational(&heading, &p, &base, 40).unwrap();
        for (a, b, d) in [(-45.0, 52.0, -14.0), (3.0, 0.5, 0.0), (60.0, -60.0, 20.0)] {
            let series = RotationSeries::sinusoid(a, b, d, 1e-15);
            let (mut x, mut y) = (vec![0.0; 2 * half], vec![0.0; 2 * half]);
            general.evaluate(&series, &mut x);
            rot.evaluate(&series, &mut y);
            assert_eq!(x, y, "{a} {b} {d}");
        }
        assert_eq!(
            HarmonicResponse::rotational(&heading, &p, &base[1..], 4).unwrap_err(),
            ResponseError::Shape { what: "base" }
        );
    }

    #[test]
    fn rejects_bad_shapes() {
        assert_eq!(
            HarmonicResponse::new(&entries(&[0.0], &[1.0], &[1.0, 2.0], &[0.0]), 4, false)
                .unwrap_err(),
            ResponseError::Shape { what: "q" }
        );
        assert!(matches!(
            HarmonicResponse::new(&entries(&[f64::NAN], &[1.0], &[1.0], &[0.0]), 4, false),
            Err(ResponseError::NonFinite {
                what: "heading_deg",
                index: 0
            })
        ));
    }
}
