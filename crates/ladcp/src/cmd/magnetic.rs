//! `ladcp magnetic`: the geomagnetic field at a place and date.

use anyhow::Context;
use clap::Args;
use ladcp_compass::{GeoPoint, geomagnetic_field, great_circle_distance_km, north_dip_pole};
use ladcp_units::UtcTime;

/// The arguments of `ladcp magnetic` cannot be evaluated (a bad date, a
/// position or date outside IGRF-14): a command-line error, exit code
/// [`crate::exit::USAGE`].
#[derive(Debug)]
pub struct BadArguments;

impl std::fmt::Display for BadArguments {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("bad command-line arguments")
    }
}

impl std::error::Error for BadArguments {}

/// `ladcp magnetic`.
#[derive(Debug, Args)]
pub struct MagneticArgs {
    /// Latitude, decimal degrees north (negative south).
    #[arg(long, allow_negative_numbers = true)]
    pub lat: f64,
    /// Longitude, decimal degrees east (negative west).
    #[arg(long, allow_negative_numbers = true)]
    pub lon: f64,
    /// Date, YYYY-MM-DD (UTC).
    #[arg(long)]
    pub date: String,
    /// Altitude above the WGS84 ellipsoid, km.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub alt_km: f64,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// The report of `ladcp magnetic`: IGRF-14 at the position and date, and the
/// great-circle distance (sphere of 6371.2 km) to that date's north dip pole.
#[derive(Debug, Clone, PartialEq)]
pub struct MagneticReport {
    /// The date as a decimal year.
    pub decimal_year: f64,
    /// The field.
    pub field: ladcp_compass::FieldElements,
    /// The north dip pole of the date.
    pub dip_pole: GeoPoint,
    /// Distance from the position to the dip pole, km.
    pub dip_pole_distance_km: f64,
}

impl MagneticReport {
    /// Evaluate for the command's arguments.
    pub fn compute(args: &MagneticArgs) -> anyhow::Result<Self> {
        let time = UtcTime::parse_iso8601(&args.date)
            .with_context(|| format!("--date {:?}", args.date))?;
        let decimal_year = time.decimal_year();
        let field = geomagnetic_field(args.lat, args.lon, args.alt_km, decimal_year).with_context(
            || {
                format!(
                    "IGRF-14 at --lat {} --lon {} --date {}",
                    args.lat, args.lon, args.date
                )
            },
        )?;
        let dip_pole = north_dip_pole(decimal_year)
            .with_context(|| format!("north dip pole for {}", args.date))?;
        let here = GeoPoint {
            lat_deg: args.lat,
            lon_deg: args.lon,
        };
        Ok(MagneticReport {
            decimal_year,
            field,
            dip_pole,
            dip_pole_distance_km: great_circle_distance_km(here, dip_pole),
        })
    }

    /// The JSON object, with exactly the documented keys.
    pub fn to_json(&self) -> serde_json::Value {
        let f = &self.field;
        serde_json::json!({
            "declination_deg": f.declination_deg,
            "inclination_deg": f.inclination_deg,
            "horizontal_nT": f.horizontal_nt,
            "total_nT": f.total_nt,
            "north_nT": f.north_nt,
            "east_nT": f.east_nt,
            "down_nT": f.down_nt,
            "dip_pole_distance_km": self.dip_pole_distance_km,
        })
    }

    /// The text form: one `key value unit` line each.
    pub fn to_text(&self) -> String {
        let f = &self.field;
        format!(
            "model                 IGRF-14 at decimal year {:.4}\n\
             declination_deg       {:.3}\n\
             inclination_deg       {:.3}\n\
             horizontal_nT         {:.1}\n\
             total_nT              {:.1}\n\
             north_nT              {:.1}\n\
             east_nT               {:.1}\n\
             down_nT               {:.1}\n\
             dip_pole_distance_km  {:.1}  (north dip pole at lat {:.3}, lon {:.3})\n",
            self.decimal_year,
            f.declination_deg,
            f.inclination_deg,
            f.horizontal_nt,
            f.total_nt,
            f.north_nt,
            f.east_nt,
            f.down_nt,
            self.dip_pole_distance_km,
            self.dip_pole.lat_deg,
            self.dip_pole.lon_deg,
        )
    }
}

/// Run `ladcp magnetic`.
pub fn run(args: &MagneticArgs) -> anyhow::Result<()> {
    let report = MagneticReport::compute(args).context(BadArguments)?;
    if args.json {
        println!("{}", report.to_json());
    } else {
        print!("{}", report.to_text());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(lat: f64, lon: f64, date: &str) -> MagneticArgs {
        MagneticArgs {
            lat,
            lon,
            date: date.into(),
            alt_km: 0.0,
            json: true,
        }
    }

    /// The JSON keys are exactly the documented ones, and the values are
    /// those of the library at the date's decimal year (1997-11-15 is day
    /// 318 of 365: 1997 + 318/365).
    #[test]
    fn json_has_exactly_the_documented_keys() {
        let r = MagneticReport::compute(&args(62.5, -38.0, "1997-11-15")).unwrap();
        assert!((r.decimal_year - (1997.0 + 318.0 / 365.0)).abs() < 1e-12);
        let j = r.to_json();
        let mut keys: Vec<&str> = j.as_object().unwrap().keys().map(String::as_str).collect();
        keys.sort_unstable();
        assert_eq!(
            keys,
            [
                "declination_deg",
                "dip_pole_distance_km",
                "down_nT",
                "east_nT",
                "horizontal_nT",
                "inclination_deg",
                "north_nT",
                "total_nT"
            ]
        );
        let f = geomagnetic_field(62.5, -38.0, 0.0, r.decimal_year).unwrap();
        assert_eq!(j["declination_deg"].as_f64(), Some(f.declination_deg));
        // Off southern Greenland in 1997 the dip pole (near 79 N 105 W) is
        // some 2500 km away.
        let d = j["dip_pole_distance_km"].as_f64().unwrap();
        assert!((2000.0..3000.0).contains(&d), "{d}");
    }

    #[test]
    fn bad_dates_and_positions_are_errors_naming_the_argument() {
        let e = MagneticReport::compute(&args(10.0, 10.0, "1997-13-01")).unwrap_err();
        assert!(
            format!("{e:#}").starts_with("--date \"1997-13-01\""),
            "{e:#}"
        );
        let e = MagneticReport::compute(&args(10.0, 10.0, "1850-01-01")).unwrap_err();
        assert!(format!("{e:#}").contains("outside IGRF-14"), "{e:#}");
        let e = MagneticReport::compute(&args(95.0, 10.0, "2000-01-01")).unwrap_err();
        assert!(
            format!("{e:#}").contains("latitude 95 is out of range"),
            "{e:#}"
        );
    }
}
