"""`ladcp.process` and `ladcp.heading` against the `ladcp` binary's own
products for the bundled example cruise: the NetCDF files (read with
xarray) variable by variable, and `heading.csv` (read with pandas)."""

import subprocess

import numpy as np
import pandas as pd
import pytest
import xarray as xr

import ladcp

from conftest import EXAMPLE

# Both sides run the same code on the same inputs; only the order of
# parallel floating-point reductions may differ between runs, which moves
# the last bits: 1e-9 relative (plus 1e-12 absolute near zero) is far above
# that and far below any physical difference (the values are m/s and m).
RTOL, ATOL = 1e-9, 1e-12
# heading.csv holds numbers with 6 decimals: half a unit of the last one.
CSV_ATOL = 5e-7 + 1e-12


def run_cli(ladcp_bin, command, out, *extra):
    subprocess.run([str(ladcp_bin), command, str(EXAMPLE), "--out", str(out), "-q", *extra],
                   check=True, capture_output=True)


def assert_same_dataset(ours: xr.Dataset, cli: xr.Dataset, cast: str, skip_attrs=()):
    assert set(ours.data_vars) | set(ours.coords) == set(cli.data_vars) | set(cli.coords), cast
    assert dict(ours.sizes) == dict(cli.sizes), cast
    # The run's own time stamps differ between the two runs.
    stamps = ("history", "date_created") + tuple(skip_attrs)
    mine = {k: v for k, v in ours.attrs.items() if k not in stamps + ("input_defects",)}
    theirs = {k: v for k, v in cli.attrs.items() if k not in stamps}
    assert mine.keys() == theirs.keys(), cast
    for k, v in theirs.items():
        np.testing.assert_equal(np.asarray(mine[k]), np.asarray(v), err_msg=f"{cast}: attribute {k}")
    for name in list(cli.data_vars) + list(cli.coords):
        a, b = ours[name], cli[name]
        at = f"{cast}: {name}"
        assert a.dims == b.dims, at
        assert a.attrs.keys() == b.attrs.keys(), at
        for k in b.attrs:
            np.testing.assert_equal(np.asarray(a.attrs[k]), np.asarray(b.attrs[k]), err_msg=f"{at}.{k}")
        assert a.encoding.get("units") == b.encoding.get("units"), at
        if np.issubdtype(b.dtype, np.datetime64):
            np.testing.assert_array_equal(a.values, b.values, err_msg=at)
        elif np.issubdtype(b.dtype, np.number):
            np.testing.assert_allclose(a.values, b.values, rtol=RTOL, atol=ATOL, err_msg=at)
        else:
            np.testing.assert_array_equal(a.values, b.values, err_msg=at)


@pytest.fixture(scope="module")
def processed_cli(ladcp_bin, tmp_path_factory):
    out = tmp_path_factory.mktemp("process")
    run_cli(ladcp_bin, "process", out)
    return out


def test_process_matches_cli_netcdf(processed_cli):
    ours = ladcp.process(EXAMPLE)
    files = sorted((processed_cli / "nc").glob("*.nc"))
    casts = {f.stem: f for f in files if f.stem != "EXAMPLE"}
    assert sorted(ours) == sorted(casts) and len(casts) == 12
    for cast, path in casts.items():
        with xr.open_dataset(path, engine="scipy") as cli:
            assert_same_dataset(ours[cast], cli.load(), cast)


def test_cast_selection_and_overrides(processed_cli):
    one = ladcp.process(EXAMPLE, casts="003")
    assert list(one) == ["003"]
    with xr.open_dataset(processed_cli / "nc" / "003.nc", engine="scipy") as cli:
        cli = cli.load()
    # The configuration records the casts processed: here only 003.
    assert_same_dataset(one["003"], cli, "003", skip_attrs=("configuration",))
    ours_config = one["003"].attrs["configuration"]
    assert 'id = "003"' in ours_config and 'id = "001"' not in ours_config
    assert ours_config.split("[[cast]]")[0] == cli.attrs["configuration"].split("[[cast]]")[0]
    # A tilt limit below every ensemble's tilt edits everything: the cast
    # then fails, and with it every cast asked for.
    with pytest.raises(ladcp.InputError), pytest.warns(RuntimeWarning, match="cast 003 failed"):
        ladcp.process(EXAMPLE, casts=["003"], editing__max_tilt_deg=0.0)
    # A stricter limit than the default keeps fewer levels or changes the profile.
    strict = ladcp.process(EXAMPLE, casts=["003"], **{"editing.max_tilt_deg": 2.0})["003"]
    base = one["003"]
    assert strict.sizes != base.sizes or not np.allclose(strict["u"], base["u"], equal_nan=True)


def test_heading_matches_cli(ladcp_bin, tmp_path):
    run_cli(ladcp_bin, "heading", tmp_path)
    datasets, table = ladcp.heading(EXAMPLE)
    assert sorted(datasets) == sorted(f.stem for f in (tmp_path / "nc").glob("*.nc") if f.stem != "EXAMPLE")
    # The corrected pass carries what only a heading fit writes: the fitted
    # correction and the SADCP windows (the (A, B) error fields are in
    # fields/<cruise>.nc, not in the per-cast NetCDF).
    assert any("heading_correction_model" in ds.attrs and "u_sadcp_start" in ds
               for ds in datasets.values()), list(datasets["001"].data_vars)
    for cast, ds in datasets.items():
        with xr.open_dataset(tmp_path / "nc" / f"{cast}.nc", engine="scipy") as cli:
            assert_same_dataset(ds, cli.load(), cast)
    csv = pd.read_csv(tmp_path / "heading.csv", dtype={"cast": str}, keep_default_na=False,
                      na_values={c: [""] for c in table.columns if c not in ("cast", "group", "flags", "why", "model")})
    assert list(table.columns) == list(csv.columns)
    assert len(table) == len(csv) == 12
    for col in table.columns:
        if pd.api.types.is_float_dtype(csv[col]):
            np.testing.assert_allclose(table[col], csv[col], rtol=0, atol=CSV_ATOL, err_msg=col)
        elif col == "applied":
            assert list(table[col]) == [str(x).lower() == "true" for x in csv[col]], col
        else:
            assert [str(x) for x in table[col]] == [str(x) for x in csv[col]], col


def test_magnetic_matches_cli(ladcp_bin):
    import json

    out = subprocess.run([str(ladcp_bin), "magnetic", "--lat", "62.5", "--lon", "-38", "--date",
                          "1997-11-15", "--json"], check=True, capture_output=True, text=True).stdout
    cli = json.loads(out)
    ours = ladcp.magnetic(62.5, -38, "1997-11-15")
    for k, v in cli.items():
        assert ours[k] == pytest.approx(v, rel=1e-12), k
    # Physics on paper: the total field is the root sum of squares of its
    # components (round-off only).
    assert ours["total_nT"] == pytest.approx(np.hypot(np.hypot(ours["north_nT"], ours["east_nT"]), ours["down_nT"]), rel=1e-12)
    assert -90 <= ours["inclination_deg"] <= 90
    with pytest.raises(ladcp.ConfigError):
        ladcp.magnetic(62.5, -38, "not a date")
