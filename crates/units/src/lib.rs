//! UTC time stamps and civil-calendar conversions for the ladcp crates.
//!
//! Every stage of LADCP processing lines up records from different clocks:
//! LADCP ensembles, CTD scans, GPS fixes, shipboard ADCP averages. This crate
//! gives them one time type, [`UtcTime`], and the conversions to and from the
//! civil calendar and ISO 8601 text, written once so no crate rolls its own.
//!
//! # Units and conventions
//!
//! - [`UtcTime`] is seconds since 1970-01-01T00:00:00Z on the POSIX time
//!   scale (UTC without leap seconds), stored as `f64`. Near the present an
//!   `f64` resolves about 0.3 microseconds, far below any instrument clock.
//! - Text is ISO 8601 `YYYY-MM-DDTHH:MM:SS[.fff]Z` (see
//!   `docs/conventions.md`); [`UtcTime::parse_iso8601`] also accepts a space
//!   instead of `T`, a missing `Z`, and `+00:00`.
//! - Decimal years ([`UtcTime::decimal_year`]) are what the geomagnetic
//!   reference field takes.
//!
//! - [`geo`]: the figure of the Earth, named once (the sphere of every
//!   great-circle distance, the WGS-84 ellipsoid); [`interp`]: linear
//!   interpolation in a table; [`seawater`]: potential temperature from
//!   in-situ temperature.
//!
//! The crate has no dependencies, so that every other workspace crate but
//! the leaf `ladcp-rdi` may use it.
//!
//! # Example
//!
//! ```
//! use ladcp_units::UtcTime;
//!
//! let t = UtcTime::parse_iso8601("2017-05-09T12:30:15.5Z").unwrap();
//! assert_eq!(t.to_iso8601_millis(), "2017-05-09T12:30:15.500Z");
//! let later = t + 89.5;
//! assert_eq!(later.to_iso8601(), "2017-05-09T12:31:45Z");
//! assert!((t.decimal_year() - 2017.353).abs() < 1e-3);
//! ```
#![deny(missing_docs)]

use std::fmt;
use std::ops::{Add, Sub};

pub mod geo;
pub mod interp;
pub mod seawater;

/// Seconds in one day.
pub const SECONDS_PER_DAY: f64 = 86_400.0;

/// A UTC instant: seconds since 1970-01-01T00:00:00Z, POSIX scale.
#[derive(Clone, Copy, Debug, PartialEq, PartialOrd, Default)]
pub struct UtcTime(pub f64);

/// A broken-down civil UTC date and time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Civil {
    /// Year, e.g. 2017.
    pub year: i32,
    /// Month, 1-12.
    pub month: u32,
    /// Day of the month, 1-31.
    pub day: u32,
    /// Hour, 0-23.
    pub hour: u32,
    /// Minute, 0-59.
    pub minute: u32,
    /// Seconds with fraction, 0 <= second < 60.
    pub second: f64,
}

/// Why a time could not be built or parsed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TimeError {
    /// A field is outside its calendar range (month 13, day 31 in April, ...).
    OutOfRange {
        /// Which field.
        field: &'static str,
        /// Its value.
        value: i64,
    },
    /// Text is not an ISO 8601 UTC time stamp.
    BadFormat {
        /// The text that was given.
        text: String,
        /// What was wrong with it.
        reason: &'static str,
    },
}

impl fmt::Display for TimeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TimeError::OutOfRange { field, value } => write!(f, "{field} {value} is out of range"),
            TimeError::BadFormat { text, reason } => {
                write!(f, "'{text}' is not an ISO 8601 UTC time: {reason}")
            }
        }
    }
}

impl std::error::Error for TimeError {}

/// Days from 1970-01-01 to the given proleptic Gregorian date.
///
/// Howard Hinnant's `days_from_civil` algorithm, exact for all `i32` years.
pub fn days_from_civil(year: i32, month: u32, day: u32) -> i64 {
    let y = i64::from(year) - i64::from(month <= 2);
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let m = i64::from(month);
    let doy = (153 * (if m > 2 { m - 3 } else { m + 9 }) + 2) / 5 + i64::from(day) - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// The proleptic Gregorian date `(year, month, day)` of a day count from 1970-01-01.
pub fn civil_from_days(days: i64) -> (i32, u32, u32) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let month = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let year = yoe + era * 400 + i64::from(month <= 2);
    (year as i32, month, day)
}

/// Whether `year` is a Gregorian leap year.
pub fn is_leap_year(year: i32) -> bool {
    (year % 4 == 0 && year % 100 != 0) || year % 400 == 0
}

/// Number of days in a month of a year.
pub fn days_in_month(year: i32, month: u32) -> u32 {
    match month {
        1 | 3 | 5 | 7 | 8 | 10 | 12 => 31,
        4 | 6 | 9 | 11 => 30,
        2 if is_leap_year(year) => 29,
        2 => 28,
        _ => 0,
    }
}

impl UtcTime {
    /// The instant of a civil UTC date and time, checking every field's range.
    pub fn from_civil(c: Civil) -> Result<Self, TimeError> {
        let range = |field, value: i64, lo: i64, hi: i64| {
            if value < lo || value > hi {
                Err(TimeError::OutOfRange { field, value })
            } else {
                Ok(())
            }
        };
        range("month", i64::from(c.month), 1, 12)?;
        range(
            "day",
            i64::from(c.day),
            1,
            i64::from(days_in_month(c.year, c.month)),
        )?;
        range("hour", i64::from(c.hour), 0, 23)?;
        range("minute", i64::from(c.minute), 0, 59)?;
        if !(0.0..61.0).contains(&c.second) {
            return Err(TimeError::OutOfRange {
                field: "second",
                value: c.second.floor() as i64,
            });
        }
        let days = days_from_civil(c.year, c.month, c.day);
        Ok(UtcTime(
            days as f64 * SECONDS_PER_DAY + f64::from(c.hour * 3600 + c.minute * 60) + c.second,
        ))
    }

    /// The instant of a date and time given field by field (seconds with fraction).
    pub fn from_ymd_hms(
        year: i32,
        month: u32,
        day: u32,
        hour: u32,
        minute: u32,
        second: f64,
    ) -> Result<Self, TimeError> {
        Self::from_civil(Civil {
            year,
            month,
            day,
            hour,
            minute,
            second,
        })
    }

    /// Seconds since 1970-01-01T00:00:00Z.
    pub fn unix_seconds(self) -> f64 {
        self.0
    }

    /// The broken-down civil date and time.
    pub fn to_civil(self) -> Civil {
        let days = (self.0 / SECONDS_PER_DAY).floor();
        let mut sod = self.0 - days * SECONDS_PER_DAY;
        if sod >= SECONDS_PER_DAY {
            sod = SECONDS_PER_DAY - 1e-9;
        }
        let (year, month, day) = civil_from_days(days as i64);
        let whole = sod.floor() as u32;
        Civil {
            year,
            month,
            day,
            hour: whole / 3600,
            minute: whole / 60 % 60,
            second: sod - f64::from(whole / 60 * 60),
        }
    }

    /// The year as a decimal number: 2017.0 at 2017-01-01T00:00:00Z, 2017.5
    /// half-way through 2017 (by elapsed seconds of that year).
    pub fn decimal_year(self) -> f64 {
        let year = self.to_civil().year;
        let start = days_from_civil(year, 1, 1) as f64 * SECONDS_PER_DAY;
        let end = days_from_civil(year + 1, 1, 1) as f64 * SECONDS_PER_DAY;
        f64::from(year) + (self.0 - start) / (end - start)
    }

    /// The instant `days` days (with fraction) after 00:00 UTC on 1 January
    /// of `year_base`, as CODAS and other day-of-year time bases count.
    pub fn from_days_since_year_start(year_base: i32, days: f64) -> Self {
        UtcTime(days_from_civil(year_base, 1, 1) as f64 * SECONDS_PER_DAY + days * SECONDS_PER_DAY)
    }

    /// Days (with fraction) since 00:00 UTC on 1 January of `year_base`.
    pub fn days_since_year_start(self, year_base: i32) -> f64 {
        (self.0 - days_from_civil(year_base, 1, 1) as f64 * SECONDS_PER_DAY) / SECONDS_PER_DAY
    }

    /// ISO 8601 with whole seconds (rounded to the nearest second), `Z` suffix.
    pub fn to_iso8601(self) -> String {
        let c = UtcTime(self.0.round()).to_civil();
        format!(
            "{:04}-{:02}-{:02}T{:02}:{:02}:{:02}Z",
            c.year,
            c.month,
            c.day,
            c.hour,
            c.minute,
            c.second.round() as u32
        )
    }

    /// ISO 8601 with milliseconds (rounded to the nearest millisecond), `Z` suffix.
    pub fn to_iso8601_millis(self) -> String {
        let ms = (self.0 * 1000.0).round();
        let whole = UtcTime((ms / 1000.0).floor()).to_civil();
        let frac = ms - (ms / 1000.0).floor() * 1000.0;
        format!(
            "{:04}-{:02}-{:02}T{:02}:{:02}:{:02}.{:03}Z",
            whole.year,
            whole.month,
            whole.day,
            whole.hour,
            whole.minute,
            whole.second.round() as u32,
            frac as u32
        )
    }

    /// Parse `YYYY-MM-DDTHH:MM:SS[.f...][Z|+00:00]`; a space may stand for
    /// `T`, and a bare date `YYYY-MM-DD` means its midnight. Offsets other
    /// than zero are converted to UTC.
    pub fn parse_iso8601(text: &str) -> Result<Self, TimeError> {
        let s = text.trim();
        let bad = |reason| TimeError::BadFormat {
            text: text.to_string(),
            reason,
        };
        let num = |part: &str, what: &'static str| -> Result<i64, TimeError> {
            if part.is_empty() || !part.bytes().all(|b| b.is_ascii_digit()) {
                return Err(bad(what));
            }
            part.parse::<i64>().map_err(|_| bad(what))
        };
        let (date, rest) = match s.find(['T', 't', ' ']) {
            Some(i) => (&s[..i], &s[i + 1..]),
            None => (s, ""),
        };
        let mut dp = date.splitn(3, '-');
        let (y, mo, d) = match (dp.next(), dp.next(), dp.next()) {
            (Some(y), Some(m), Some(d)) if y.len() == 4 => (y, m, d),
            _ => return Err(bad("expected YYYY-MM-DD")),
        };
        let (year, month, day) = (
            num(y, "bad year")?,
            num(mo, "bad month")?,
            num(d, "bad day")?,
        );
        let (clock, offset_s) = if rest.is_empty() {
            ("00:00:00", 0.0)
        } else if let Some(c) = rest.strip_suffix(['Z', 'z']) {
            (c, 0.0)
        } else if let Some(i) = rest.rfind(['+', '-']) {
            let (c, off) = rest.split_at(i);
            let sign = if off.starts_with('-') { -1.0 } else { 1.0 };
            let off = &off[1..];
            let (oh, om) = match off.split_once(':') {
                Some((h, m)) => (num(h, "bad offset")?, num(m, "bad offset")?),
                None if off.len() == 4 && off.is_ascii() => {
                    (num(&off[..2], "bad offset")?, num(&off[2..], "bad offset")?)
                }
                None => (num(off, "bad offset")?, 0),
            };
            (c, sign * (oh * 3600 + om * 60) as f64)
        } else {
            (rest, 0.0)
        };
        let mut cp = clock.splitn(3, ':');
        let (h, mi, sec) = match (cp.next(), cp.next(), cp.next()) {
            (Some(h), Some(m), Some(s)) => (h, m, s),
            (Some(h), Some(m), None) => (h, m, "0"),
            _ => return Err(bad("expected HH:MM:SS")),
        };
        let (whole, frac) = match sec.split_once('.') {
            Some((w, f)) => (w, f),
            None => (sec, ""),
        };
        let mut second = num(whole, "bad seconds")? as f64;
        if sec.contains('.') {
            num(frac, "bad fraction of a second")?;
            second += format!("0.{frac}")
                .parse::<f64>()
                .map_err(|_| bad("bad fraction"))?;
        }
        let year = i32::try_from(year).map_err(|_| bad("year out of range"))?;
        let t = Self::from_ymd_hms(
            year,
            month as u32,
            day as u32,
            u32::try_from(num(h, "bad hour")?).map_err(|_| bad("bad hour"))?,
            u32::try_from(num(mi, "bad minute")?).map_err(|_| bad("bad minute"))?,
            second,
        )
        .map_err(|e| match e {
            TimeError::OutOfRange { field, .. } => TimeError::BadFormat {
                text: text.to_string(),
                reason: match field {
                    "month" => "month out of range",
                    "day" => "day out of range",
                    "hour" => "hour out of range",
                    "minute" => "minute out of range",
                    _ => "second out of range",
                },
            },
            other => other,
        })?;
        Ok(UtcTime(t.0 - offset_s))
    }
}

impl Add<f64> for UtcTime {
    type Output = UtcTime;
    fn add(self, seconds: f64) -> UtcTime {
        UtcTime(self.0 + seconds)
    }
}

impl Sub<f64> for UtcTime {
    type Output = UtcTime;
    fn sub(self, seconds: f64) -> UtcTime {
        UtcTime(self.0 - seconds)
    }
}

impl Sub for UtcTime {
    type Output = f64;
    /// Seconds from `rhs` to `self`.
    fn sub(self, rhs: UtcTime) -> f64 {
        self.0 - rhs.0
    }
}

impl fmt::Display for UtcTime {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.to_iso8601_millis())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn epoch_and_known_dates() {
        assert_eq!(days_from_civil(1970, 1, 1), 0);
        // 2000-03-01 is day 11017 (checked with `date -d 2000-03-01 +%s` / 86400).
        assert_eq!(days_from_civil(2000, 3, 1), 11_017);
        assert_eq!(civil_from_days(11_017), (2000, 3, 1));
        // 1900 is not a leap year, 2000 is.
        assert_eq!(days_in_month(1900, 2), 28);
        assert_eq!(days_in_month(2000, 2), 29);
        // `date -u -d 2017-05-09T12:30:15Z +%s` = 1494333015
        let t = UtcTime::parse_iso8601("2017-05-09T12:30:15Z").unwrap();
        assert_eq!(t.0, 1_494_333_015.0);
    }

    #[test]
    fn civil_round_trip_over_centuries() {
        for days in (-80_000..80_000).step_by(17) {
            let (y, m, d) = civil_from_days(days);
            assert_eq!(days_from_civil(y, m, d), days);
            assert!(d >= 1 && d <= days_in_month(y, m));
        }
    }

    #[test]
    fn parse_variants() {
        let want = UtcTime::from_ymd_hms(2015, 1, 13, 4, 5, 6.25).unwrap();
        for text in [
            "2015-01-13T04:05:06.25Z",
            "2015-01-13 04:05:06.250",
            "2015-01-13T04:05:06.25+00:00",
            "2015-01-13T06:05:06.25+02:00",
            "2015-01-13T03:05:06.25-0100",
        ] {
            let got = UtcTime::parse_iso8601(text).unwrap();
            assert!((got.0 - want.0).abs() < 1e-6, "{text}");
        }
        assert_eq!(
            UtcTime::parse_iso8601("2015-01-13").unwrap().0,
            days_from_civil(2015, 1, 13) as f64 * SECONDS_PER_DAY
        );
    }

    #[test]
    fn parse_rejects_garbage() {
        for text in [
            "",
            "2015-13-01T00:00:00Z",
            "2015-02-29T00:00:00Z",
            "2015-01-01T24:00:00Z",
            "15-01-01T00:00:00Z",
            "2015-01-01T00:0x:00Z",
            "2015-01-01T00:00:00.Z",
        ] {
            assert!(UtcTime::parse_iso8601(text).is_err(), "{text}");
        }
    }

    #[test]
    fn format_rounds_not_truncates() {
        let t = UtcTime::from_ymd_hms(2017, 12, 31, 23, 59, 59.9996).unwrap();
        assert_eq!(t.to_iso8601_millis(), "2018-01-01T00:00:00.000Z");
        assert_eq!(t.to_iso8601(), "2018-01-01T00:00:00Z");
        let t = UtcTime::from_ymd_hms(1969, 12, 31, 23, 0, 1.5).unwrap();
        assert_eq!(t.to_iso8601_millis(), "1969-12-31T23:00:01.500Z");
    }

    #[test]
    fn decimal_year_and_day_bases() {
        let t = UtcTime::from_ymd_hms(2016, 7, 2, 0, 0, 0.0).unwrap();
        // 2016 is a leap year: 1 July 2016 is day 182 (0-based), and 2 July is
        // day 183 of 366, i.e. exactly the middle.
        assert!((t.decimal_year() - 2016.5).abs() < 1e-12);
        let codas = UtcTime::from_days_since_year_start(2015, 12.5);
        assert_eq!(codas.to_iso8601(), "2015-01-13T12:00:00Z");
        assert!((codas.days_since_year_start(2015) - 12.5).abs() < 1e-9);
    }
}
