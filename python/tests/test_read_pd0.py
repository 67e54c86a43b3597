"""`ladcp.read_pd0` against the independent reference readings of the real
PD0 files (`shared/data/rdi/ref/*.json.gz`, schema `pd0-oracle/1`), as
`crates/rdi/tests/it/oracle.rs` compares the Rust decoder with them: every
ensemble, every field this Dataset carries, after undoing the unit scaling."""

import gzip
import json
from pathlib import Path

import numpy as np
import pytest

import ladcp

from conftest import SHARED


def pd0_files():
    files = sorted((SHARED / "rdi").glob("*.*")) + sorted(SHARED.glob("casts/*/*.000"))
    return [f for f in files if f.suffix.lower() in (".000", ".pd0", ".enx", ".enr")]


def reference(path: Path):
    with gzip.open(SHARED / "rdi" / "ref" / f"{path.stem}.json.gz", "rt") as f:
        return json.load(f)


def test_all_shared_files_are_found():
    # The 16 shared PD0 files, as the Rust oracle test requires.
    assert len(pd0_files()) >= 16, pd0_files()


def scaled(values, scale):
    """Stored integers back from a scaled float: exact, since every stored
    value is an integer and the scale a power of ten (rounding undoes the
    division's round-off, far below half a unit)."""
    return np.round(np.asarray(values, dtype=float) * scale)


@pytest.mark.parametrize("path", pd0_files(), ids=lambda p: p.name)
def test_matches_reference_reading(path):
    ref = reference(path)
    ds, diagnostics = ladcp.read_pd0(path, dump=True)
    ens = ref["ensembles"]
    assert ds.sizes["time"] == len(ens) == ref["structure"]["n_ensembles"]
    assert ds.attrs["bytes"] == ref["file"]["size"]

    def per_ensemble(key):
        return np.array([e[key] for e in ens], dtype=float)

    np.testing.assert_array_equal(ds["offset"].values, per_ensemble("offset"))
    np.testing.assert_array_equal(ds["ensemble"].values, per_ensemble("number"))
    for var, key, scale in [
        ("heading", "heading_cdeg", 100),
        ("pitch", "pitch_cdeg", 100),
        ("roll", "roll_cdeg", 100),
        ("temperature", "temperature_cdegC", 100),
        ("transducer_depth", "depth_dm", 10),
        ("salinity", "salinity_ppt", 1),
        ("sound_speed", "speed_of_sound_m_s", 1),
        ("n_cells", "n_cells", 1),
        ("cell_size", "cell_size_cm", 100),
        ("bin1_distance", "bin1_dist_cm", 100),
        ("heading_std", "heading_std_deg", 1),
        ("pitch_std", "pitch_std_ddeg", 10),
        ("roll_std", "roll_std_ddeg", 10),
    ]:
        np.testing.assert_array_equal(scaled(ds[var].values, scale), per_ensemble(key), err_msg=var)
    # Pressure: the i32 reading in dbar (1 daPa = 0.001 dbar); 1e-9 dbar is
    # round-off, as in the Rust test.
    p = np.array([np.nan if e["pressure_daPa_i32"] is None else e["pressure_daPa_i32"] / 1000 for e in ens])
    np.testing.assert_allclose(ds["pressure"].values, p, rtol=0, atol=1e-9)
    # Time: epoch seconds with hundredths; the Rust test's 1e-5 s.
    t = ds["time"].values.astype("datetime64[ns]").astype(np.int64) / 1e9
    np.testing.assert_allclose(t, per_ensemble("time_epoch"), rtol=0, atol=1e-5)
    up = np.array([e["orientation"] == "up" for e in ens])
    np.testing.assert_array_equal(ds["up_looking"].values, up)

    vel = ds["velocity"].values
    arrays = {k: ds[k].values for k in ("correlation", "echo", "percent_good")}
    has_bt = "bt_range" in ds
    for i, e in enumerate(ens):
        nc, nb = e["n_cells"], e["n_beams"]
        at = f"{path.name} ensemble {i} at byte {e['offset']}"
        if "velocity_mm_s" in e:
            want = np.asarray(e["velocity_mm_s"], dtype=float).reshape(nc, nb)
            want[want == -32768] = np.nan
            got = scaled(vel[i, :nc, :nb], 1000)
            np.testing.assert_array_equal(got, want, err_msg=at)
        for key, got in arrays.items():
            if key in e:
                want = np.asarray(e[key], dtype=float).reshape(nc, nb)
                np.testing.assert_array_equal(got[i, :nc, :nb], want, err_msg=f"{at}: {key}")
        # Padding beyond this ensemble's cells is missing, not zero.
        assert np.isnan(vel[i, nc:, :]).all(), at
        bt = e.get("bt")
        assert (bt is not None) <= has_bt, at
        if bt is not None:
            k = min(4, nb)
            rng = np.asarray(bt["range_cm"][:k], dtype=float)
            rng[rng == 0] = np.nan
            np.testing.assert_array_equal(scaled(ds["bt_range"].values[i, :k], 100), rng, err_msg=at)
            v = np.asarray(bt["velocity_mm_s"][:k], dtype=float)
            v[v == -32768] = np.nan
            np.testing.assert_array_equal(scaled(ds["bt_velocity"].values[i, :k], 1000), v, err_msg=at)
            for var, key in [("bt_correlation", "correlation"), ("bt_eval_amp", "eval_amp"),
                             ("bt_percent_good", "percent_good")]:
                np.testing.assert_array_equal(ds[var].values[i, :k], bt[key][:k], err_msg=f"{at}: {var}")

    # The setup of the first ensemble.
    dec = ref["config"]["decoded"]
    raw = ref["config"]["raw"]
    assert ds.attrs.get("frequency_khz") == dec["frequency_khz"]
    assert ds.attrs["coordinate_system"] == dec["coord_system"] == ds["velocity"].attrs["coordinate_system"]
    assert ds.attrs.get("beam_angle_deg") == dec["beam_angle_deg"]
    assert ds.attrs["beam_pattern"] == dec["beam_pattern"]
    assert ds.attrs["firmware"] == dec["firmware"]
    assert bool(ds.attrs["tilts_used"]) == dec["tilts_used"]
    assert ds.attrs["ping_interval_s"] == pytest.approx(dec["ping_interval_s"], abs=1e-9)
    assert ds.attrs["n_cells"] == raw["n_cells"] and ds.attrs["n_beams"] == raw["n_beams"]
    assert ds.attrs.get("serial_number") == raw.get("serial_number")
    assert round(ds.attrs["cell_size_m"] * 100) == raw["cell_size_cm"]
    assert round(ds.attrs["blank_m"] * 100) == raw["blank_cm"]

    # Structure: the truncated tail (if any) is the only defect, at its offset.
    defects = [d for d in diagnostics if d["defect"]]
    assert len(ds.attrs["defects"]) == len(defects)
    tail = ref["structure"].get("truncated_tail")
    if tail is None:
        assert defects == []
    else:
        assert len(defects) == 1
        assert defects[0]["kind"] == "truncated"
        assert defects[0]["offset"] == tail["offset"]
        assert f"byte {tail['offset']}" in ds.attrs["defects"][0]
        assert path.name in ds.attrs["defects"][0]
    others = sum((ref["structure"].get("non_ensemble_records_by_source_id") or {}).values())
    assert ds.attrs["other_records"] == others


def test_layout_and_cf_names(shared):
    path = shared / "casts" / "AB1705_004" / "AB1705_004_01m.000"
    ds = ladcp.read_pd0(path)
    assert dict(ds.sizes) == {"time": 2523, "cell": ds.attrs["n_cells"], "beam": 4}
    assert ds["velocity"].dims == ("time", "cell", "beam")
    assert ds["heading"].attrs["standard_name"] == "platform_orientation"
    assert ds["pressure"].attrs["units"] == "dbar"
    assert ds["temperature"].attrs["standard_name"] == "sea_water_temperature"
    assert list(ds["component"].values) == ["beam1", "beam2", "beam3", "beam4"]
    # Cell centres: bin 1 distance plus whole cells, m.
    r = ds["range"].values
    np.testing.assert_allclose(np.diff(r), ds.attrs["cell_size_m"], rtol=0, atol=1e-12)
    assert r[0] == ds.attrs["bin1_distance_m"]
    assert ds.attrs["orientation"] == "down"


def test_arrays_are_the_decoders_own_memory(shared):
    """The profile arrays are the Rust vectors handed to numpy (no copy):
    their memory belongs to a Rust container, not to numpy."""
    ds = ladcp.read_pd0(shared / "casts" / "AB1705_004" / "AB1705_004_01m.000")
    for name in ("velocity", "echo", "heading"):
        base = ds[name].values
        while isinstance(base.base, np.ndarray):
            base = base.base
        assert not base.flags.owndata and type(base.base).__name__ == "PySliceContainer", name
