"""Errors carry their locations: damaged PD0 files (byte offsets), bad
configuration (file, key, line), bad overrides (the key)."""

import gzip
import json

import pytest

import ladcp

from conftest import EXAMPLE, SHARED

PD0 = SHARED / "casts" / "AB1705_004" / "AB1705_004_01m.000"


def offsets():
    with gzip.open(SHARED / "rdi" / "ref" / "AB1705_004_01m.json.gz", "rt") as f:
        return [e["offset"] for e in json.load(f)["ensembles"]]


def test_exceptions_are_ladcp_errors():
    assert issubclass(ladcp.InputError, ladcp.LadcpError)
    assert issubclass(ladcp.ConfigError, ladcp.LadcpError)
    assert issubclass(ladcp.LadcpError, Exception)


def test_truncated_file_names_the_offset(tmp_path):
    off = offsets()
    cut = off[10] + 50  # inside ensemble 10
    path = tmp_path / "cut.000"
    path.write_bytes(PD0.read_bytes()[:cut])
    ds = ladcp.read_pd0(path)
    assert ds.sizes["time"] == 10
    assert len(ds.attrs["defects"]) == 1
    assert f"byte {off[10]}: truncated record" in ds.attrs["defects"][0]
    assert str(path) in ds.attrs["defects"][0]
    with pytest.raises(ladcp.InputError) as e:
        ladcp.read_pd0(path, strict=True)
    assert e.value.offset == off[10]
    assert e.value.file == str(path)
    assert f"byte {off[10]}" in str(e.value) and str(path) in str(e.value)


def test_garbled_bytes_are_reported_where_they_are(tmp_path):
    off = offsets()
    data = bytearray(PD0.read_bytes()[: off[6]])
    # Overwrite a byte in the middle of ensemble 3: its checksum fails.
    data[off[3] + 100] ^= 0xFF
    path = tmp_path / "garbled.000"
    path.write_bytes(bytes(data))
    ds, diagnostics = ladcp.read_pd0(path, dump=True)
    assert ds.sizes["time"] == 5
    assert list(ds["offset"].values) == [off[k] for k in (0, 1, 2, 4, 5)]
    bad = [d for d in diagnostics if d["defect"]]
    assert bad and bad[0]["offset"] == off[3], bad
    assert f"byte {off[3]}" in ds.attrs["defects"][0]


def test_no_ensemble_at_all(tmp_path):
    path = tmp_path / "junk.000"
    path.write_bytes(bytes(range(256)) * 8)
    with pytest.raises(ladcp.InputError, match="no PD0 ensemble") as e:
        ladcp.read_pd0(path)
    assert e.value.offset == 0 and str(path) in str(e.value)


def test_missing_file(tmp_path):
    path = tmp_path / "nope.000"
    with pytest.raises(ladcp.InputError, match="nope.000"):
        ladcp.read_pd0(path)


def test_bad_cruise_key_names_file_key_and_line(tmp_path):
    (tmp_path / "m.000").write_bytes(PD0.read_bytes()[:20000])
    toml = tmp_path / "cruise.toml"
    toml.write_text('[cruise]\nname = "X"\n\n[[cast]]\nid = "1"\ndown = "m.000"\ndwn = "m.000"\n')
    with pytest.raises(ladcp.ConfigError) as e:
        ladcp.process(toml)
    assert e.value.line == 7
    assert str(toml) in str(e.value) and ":7" in str(e.value) and "dwn" in str(e.value)


def test_missing_input_file_names_key(tmp_path):
    toml = tmp_path / "cruise.toml"
    toml.write_text('[cruise]\nname = "X"\n[[cast]]\nid = "1"\ndown = "gone.000"\n')
    with pytest.raises(ladcp.ConfigError) as e:
        ladcp.process(toml)
    assert e.value.key == "cast[0].down" and e.value.line == 5


def test_bad_overrides_name_the_key():
    with pytest.raises(ladcp.ConfigError) as e:
        ladcp.process(EXAMPLE, casts="001", editing__no_such_key=1)
    assert e.value.key == "editing.no_such_key" and "no_such_key" in str(e.value)
    with pytest.raises(ladcp.ConfigError) as e:
        ladcp.process(EXAMPLE, casts="001", nosection__x=1)
    assert e.value.key == "nosection.x" and "processing" in str(e.value)
    with pytest.raises(ladcp.ConfigError) as e:
        ladcp.process(EXAMPLE, casts="001", editing__max_tilt_deg="steep")
    assert e.value.key == "editing.max_tilt_deg"
    with pytest.raises(ladcp.ConfigError, match="no cast 'zzz'"):
        ladcp.process(EXAMPLE, casts="zzz")


def test_heading_needs_sadcp(tmp_path):
    (tmp_path / "m.000").write_bytes(PD0.read_bytes()[:20000])
    toml = tmp_path / "cruise.toml"
    toml.write_text('[cruise]\nname = "X"\n[[cast]]\nid = "1"\ndown = "m.000"\n')
    with pytest.raises(ladcp.ConfigError, match="sadcp"):
        ladcp.heading(toml)
