//! Choosing the SADCP profiles of a cast and averaging them.

use ladcp_sadcp::{SelectError, WindowOptions, select_cast};

use crate::{data, profile, t};

/// Profiles every 300 s centred at 0 ... 6000 s, `u` = centre / 1000 m/s,
/// `v` = 0.1 m/s, cells at 30, 40, 50 m.
fn ticking() -> ladcp_sadcp::SadcpData {
    data(
        (0..=20)
            .map(|k| {
                let c = 300.0 * f64::from(k);
                let u = c / 1000.0;
                profile(c, &[(30.0, u, 0.1), (40.0, u, 0.1), (50.0, u, 0.1)])
            })
            .collect(),
    )
}

#[test]
fn windows_hold_the_profiles_whose_intervals_overlap_the_first_and_last_minutes() {
    let opts = WindowOptions::default();
    let cast = select_cast(&ticking(), t(1000.0), t(4000.0), 26.99, -79.62, &opts).unwrap();
    // Start window [1000, 2200] s: intervals (c - 150, c + 150) overlap it
    // for 850 < c < 2350, i.e. c = 900, 1200, 1500, 1800, 2100.
    assert_eq!((cast.start.from, cast.start.to), (t(1000.0), t(2200.0)));
    assert_eq!(cast.start.n_profiles, 5);
    let cell = cast.start.cells[0];
    assert_eq!(cell.n, 5);
    // Mean of 0.9 ... 2.1 by 0.3 is 1.5; sample std sqrt((2*0.36 + 2*0.09) / 4).
    assert!((cell.u_m_s - 1.5).abs() < 1e-12);
    assert!((cell.u_std_m_s - 0.225_f64.sqrt()).abs() < 1e-12);
    assert!((cell.v_m_s - 0.1).abs() < 1e-12);
    assert!(cell.v_std_m_s.abs() < 1e-12);
    // End window [2800, 4000] s: 2650 < c < 4150, c = 2700 ... 3900, mean 3.3.
    assert_eq!(cast.end.n_profiles, 5);
    assert!((cast.end.cells[2].u_m_s - 3.3).abs() < 1e-12);
    assert_eq!(
        cast.end.cells.iter().map(|c| c.depth_m).collect::<Vec<_>>(),
        [30.0, 40.0, 50.0]
    );
}

#[test]
fn an_interval_that_only_touches_the_window_is_not_in_it() {
    // Start 1050 s: the interval of c = 900 ends at 1050 exactly.
    let cast = select_cast(
        &ticking(),
        t(1050.0),
        t(4000.0),
        26.99,
        -79.62,
        &WindowOptions::default(),
    )
    .unwrap();
    // 900 < c < 2400 excludes 900 and 2400: c = 1200 ... 2100.
    assert_eq!(cast.start.n_profiles, 4);
    // One profile alone: no spread.
    let one = WindowOptions {
        window_minutes: 1.0,
        ..WindowOptions::default()
    };
    let cast = select_cast(&ticking(), t(1200.0), t(4000.0), 26.99, -79.62, &one).unwrap();
    assert_eq!(cast.start.n_profiles, 1);
    assert!(cast.start.cells[0].u_std_m_s.is_nan());
}

#[test]
fn a_cast_outside_the_sadcp_time_span_is_a_clear_error() {
    let e = select_cast(
        &ticking(),
        t(10_000.0),
        t(12_000.0),
        26.99,
        -79.62,
        &WindowOptions::default(),
    )
    .unwrap_err();
    // The SADCP spans the first interval start (-150 s) to the last end (6150 s).
    assert_eq!(
        e,
        SelectError::OutsideTimeSpan {
            cast_start: t(10_000.0),
            cast_end: t(12_000.0),
            sadcp_start: t(-150.0),
            sadcp_end: t(6150.0),
        }
    );
    assert_eq!(
        e.to_string(),
        "cast from 2015-01-13T02:46:40.000Z to 2015-01-13T03:20:00.000Z lies outside the SADCP \
         time span 2015-01-12T23:57:30.000Z to 2015-01-13T01:42:30.000Z"
    );
    let e = select_cast(
        &data(vec![]),
        t(0.0),
        t(1.0),
        0.0,
        0.0,
        &WindowOptions::default(),
    );
    assert_eq!(e.unwrap_err(), SelectError::NoData);
    let e = select_cast(
        &ticking(),
        t(1.0),
        t(0.0),
        0.0,
        0.0,
        &WindowOptions::default(),
    );
    assert!(matches!(e.unwrap_err(), SelectError::BadCast { .. }));
}

#[test]
fn a_gap_over_both_windows_is_an_error_and_one_empty_window_is_returned_empty() {
    let mut d = ticking();
    d.profiles
        .retain(|p| p.time < t(1000.0) || p.time > t(5000.0));
    let opts = WindowOptions::default();
    let e = select_cast(&d, t(2000.0), t(4000.0), 26.99, -79.62, &opts).unwrap_err();
    assert!(matches!(
        e,
        SelectError::NoProfilesInWindows { minutes: 20.0, .. }
    ));
    // A cast starting before the record: its start window is empty, its end is not.
    let cast = select_cast(&ticking(), t(-3000.0), t(600.0), 26.99, -79.62, &opts).unwrap();
    assert_eq!(cast.start.n_profiles, 0);
    assert!(cast.start.cells.is_empty());
    // End window [-600, 600]: -750 < c < 750, so c = 0, 300, 600.
    assert_eq!(cast.end.n_profiles, 3);
}

#[test]
fn a_depth_grid_that_changes_inside_a_window_gives_the_union_of_cells() {
    let d = data(vec![
        profile(0.0, &[(30.0, 0.1, 0.0), (40.0, 0.2, 0.0)]),
        profile(300.0, &[(30.0, 0.3, 0.0), (40.0, 0.4, 0.0)]),
        profile(600.0, &[]),
        profile(900.0, &[(35.0, 0.5, 0.0), (45.0, 0.6, 0.0)]),
    ]);
    let cast = select_cast(
        &d,
        t(0.0),
        t(900.0),
        26.99,
        -79.62,
        &WindowOptions::default(),
    )
    .unwrap();
    let w = &cast.start;
    assert_eq!(w.n_profiles, 4);
    assert_eq!(w.n_empty_profiles, 1);
    let got: Vec<(f64, f64, usize)> = w.cells.iter().map(|c| (c.depth_m, c.u_m_s, c.n)).collect();
    // 30 m: (0.1 + 0.3) / 2; 40 m: (0.2 + 0.4) / 2; 35 and 45 m: one profile each.
    let want = [
        (30.0, 0.2, 2),
        (35.0, 0.5, 1),
        (40.0, 0.3, 2),
        (45.0, 0.6, 1),
    ];
    for (g, w) in got.iter().zip(&want) {
        assert_eq!((g.0, g.2), (w.0, w.2));
        assert!((g.1 - w.1).abs() < 1e-12);
    }
    assert_eq!(got.len(), want.len());
}

#[test]
fn a_ship_far_from_the_cast_is_warned_about_with_the_distance() {
    let mut d = ticking();
    // 0.1 degree north of the cast: R * 0.1 * pi / 180 = 11.12 km on the
    // sphere of every great-circle distance (IGRF's R = 6371.2 km).
    for p in &mut d.profiles {
        p.lat_deg += 0.1;
    }
    d.profiles[4].lat_deg = f64::NAN;
    let cast = select_cast(
        &d,
        t(1000.0),
        t(4000.0),
        26.99,
        -79.62,
        &WindowOptions::default(),
    )
    .unwrap();
    let w = cast.position_warning.unwrap();
    let expected_km = ladcp_units::geo::EARTH_RADIUS_KM * 0.1_f64.to_radians();
    // f64 rounding of the degree offsets only.
    assert!(
        (w.distance_km - expected_km).abs() < 1e-6,
        "{} {}",
        w.distance_km,
        expected_km
    );
    assert_eq!(w.limit_km, 5.0);
    // The profile centred at 1200 s (index 4) has no position and is counted.
    assert_eq!(cast.n_unpositioned, 1);
}
