"""ladcp: lowered-ADCP processing at Rust speed, returning xarray and pandas.

Functions
---------
read_pd0(path, *, dump=False, strict=False) -> xarray.Dataset
    A Teledyne RDI PD0 file (dimensions ``time``, ``cell``, ``beam``).
process(cruise_toml, casts=None, **overrides) -> dict[str, xarray.Dataset]
    ``ladcp process`` in memory: each cast's NetCDF product.
heading(cruise_toml, casts=None, **overrides) -> (dict[str, xarray.Dataset], pandas.DataFrame)
    ``ladcp heading`` in memory: the corrected casts and ``heading.csv``.
magnetic(lat, lon, date, alt_km=0.0) -> dict
    IGRF-14 at a place and date (``ladcp magnetic --json``).

Overrides are processing configuration keys of ``cruise.toml``, written
``section__key=value`` (``editing__max_tilt_deg=15``,
``heading__search__window=3``) or, unpacked from a dict, ``"section.key"``.
Accepted sections: ``processing``, ``editing``, ``inversion``, ``heading``,
``output`` (``ladcp config`` prints every key with its default). An unknown
section or key, or a value of the wrong type, raises :class:`ConfigError`
naming the key.

Errors are :class:`InputError` (bad or unreadable data: the message names
the file and the byte offset or line; attributes ``file``, ``offset``,
``line``) and :class:`ConfigError` (bad configuration: the message names the
file, key and line; attributes ``file``, ``key``, ``line``), both
subclasses of :class:`LadcpError`. The work runs in Rust with the GIL
released.
"""

from __future__ import annotations

import os
import warnings

import numpy as np
import pandas as pd
import xarray as xr

from . import _ladcp
from ._ladcp import ConfigError, InputError, LadcpError, OVERRIDE_SECTIONS

__all__ = [
    "ConfigError",
    "InputError",
    "LadcpError",
    "OVERRIDE_SECTIONS",
    "heading",
    "magnetic",
    "process",
    "read_pd0",
]
__version__ = "0.1.0"

_NAT = np.iinfo(np.int64).min

# Names of the four velocity components in each recorded frame.
_COMPONENTS = {
    "beam": ["beam1", "beam2", "beam3", "beam4"],
    "instrument": ["x", "y", "z", "error"],
    "ship": ["starboard", "forward", "up", "error"],
    "earth": ["east", "north", "up", "error"],
}

# Per-ensemble series: Rust name -> (variable, attributes).
_SERIES = {
    "heading_deg": ("heading", {"standard_name": "platform_orientation", "units": "degree",
                                "long_name": "heading, clockwise from magnetic north (as recorded)"}),
    "pitch_deg": ("pitch", {"standard_name": "platform_pitch", "units": "degree",
                            "long_name": "pitch (tilt 1)"}),
    "roll_deg": ("roll", {"standard_name": "platform_roll", "units": "degree",
                          "long_name": "roll (tilt 2)"}),
    "temperature_deg_c": ("temperature", {"standard_name": "sea_water_temperature",
                                          "units": "degree_Celsius",
                                          "long_name": "transducer temperature"}),
    "pressure_dbar": ("pressure", {"standard_name": "sea_water_pressure_due_to_sea_water",
                                   "units": "dbar", "long_name": "pressure"}),
    "transducer_depth_m": ("transducer_depth", {"units": "m", "positive": "down",
                                                "long_name": "depth of transducer (ED, as recorded)"}),
    "sound_speed_m_s": ("sound_speed", {"standard_name": "speed_of_sound_in_sea_water",
                                        "units": "m s-1", "long_name": "speed of sound (EC)"}),
    "salinity_psu": ("salinity", {"standard_name": "sea_water_salinity", "units": "1e-3",
                                  "long_name": "salinity setting (ES)"}),
    "heading_std_deg": ("heading_std", {"units": "degree", "long_name": "heading standard deviation"}),
    "pitch_std_deg": ("pitch_std", {"units": "degree", "long_name": "pitch standard deviation"}),
    "roll_std_deg": ("roll_std", {"units": "degree", "long_name": "roll standard deviation"}),
    "n_cells": ("n_cells", {"units": "1", "long_name": "depth cells in this ensemble"}),
    "cell_size_m": ("cell_size", {"units": "m", "long_name": "depth cell length"}),
    "bin1_distance_m": ("bin1_distance", {"units": "m", "long_name": "distance to the centre of cell 1"}),
}

_PROFILES = {
    "velocity": ("velocity", {"units": "m s-1"}),
    "correlation": ("correlation", {"units": "1", "long_name": "correlation magnitude (counts, 0-255)"}),
    "echo": ("echo", {"units": "1", "long_name": "echo intensity (counts)"}),
    "percent_good": ("percent_good", {"units": "percent", "long_name": "percent good"}),
}

_BOTTOM_TRACK = {
    "bt_range": {"units": "m", "long_name": "bottom-track range along each beam (NaN: no detection)"},
    "bt_velocity": {"units": "m s-1"},
    "bt_correlation": {"units": "1", "long_name": "bottom-track correlation magnitude (counts)"},
    "bt_eval_amp": {"units": "1", "long_name": "bottom-track evaluation amplitude (counts)"},
    "bt_percent_good": {"units": "percent", "long_name": "bottom-track percent good"},
}


def _times(seconds: np.ndarray) -> np.ndarray:
    """Seconds since 1970 (hundredths, as the instrument clock keeps them) to datetime64[ns]."""
    ok = np.isfinite(seconds)
    centi = np.where(ok, np.round(np.where(ok, seconds, 0.0) * 100.0), 0.0).astype(np.int64)
    ns = np.where(ok, centi * 10_000_000, _NAT)
    return ns.view("datetime64[ns]")


def read_pd0(path, *, dump: bool = False, strict: bool = False):
    """Read a PD0 file into an ``xarray.Dataset``.

    Dimensions ``time`` (ensembles), ``cell`` and ``beam`` (padded with NaN
    to the most any ensemble has). ``velocity`` is in its recorded frame,
    named by the ``coordinate_system`` attribute (and the ``component``
    coordinate); bad velocities are NaN. Heading, pitch, roll, pressure,
    temperature, correlation, echo intensity, percent good and bottom track
    (``bt_*``, on ``time`` x ``beam``) carry CF names and units; the
    instrument setup of the first ensemble is in the attributes, with the
    fields that change within the file in ``config_varies``.

    The decoder never fails on bad data: every defect (junk, corrupt or
    truncated records, unreadable blocks) is a line of the ``defects``
    attribute naming the file and byte offset. With ``dump=True`` the
    diagnostics are also returned as a list of dicts (``offset``,
    ``length``, ``kind``, ``defect``, ``message``): ``(dataset, diagnostics)``.
    With ``strict=True`` the first defect raises :class:`InputError`
    instead. A file with no ensemble at all raises :class:`InputError`.
    """
    raw = _ladcp.read_pd0(os.fspath(path), strict)
    nt, nc, nb = raw["shape"]
    setup = dict(raw["setup"])
    frame = raw["coordinate_system"]
    components = (_COMPONENTS.get(frame, []) + [f"beam{k + 1}" for k in range(nb)])[:nb]
    series = raw["series"]
    cell_size = series["cell_size_m"][0]
    bin1 = series["bin1_distance_m"][0]
    coords = {
        "time": ("time", _times(raw["time_s"]), {"standard_name": "time", "long_name": "instrument clock (taken as UTC)"}),
        "cell": ("cell", np.arange(1, nc + 1, dtype=np.int32), {"long_name": "depth cell number"}),
        "beam": ("beam", np.arange(1, nb + 1, dtype=np.int32), {"long_name": "beam number"}),
        "range": ("cell", bin1 + cell_size * np.arange(nc), {
            "units": "m", "long_name": "distance from the transducer to the cell centre (first ensemble's setup)"}),
        "component": ("beam", np.array(components), {
            "long_name": f"velocity component in {frame} coordinates"}),
    }
    data = {
        "ensemble": ("time", raw["number"], {"long_name": "ensemble number"}),
        "offset": ("time", raw["offset"], {"units": "byte", "long_name": "byte offset of the ensemble in the file"}),
        "up_looking": ("time", raw["up_looking"], {"long_name": "transducer facing up (orientation switch)"}),
    }
    for key, (name, attrs) in _SERIES.items():
        data[name] = ("time", series[key], attrs)
    shape3 = (nt, nc, nb)
    for key, (name, attrs) in _PROFILES.items():
        attrs = dict(attrs)
        if key == "velocity":
            attrs.update(long_name=f"velocity in {frame} coordinates", coordinate_system=frame)
        data[name] = (("time", "cell", "beam"), raw["profiles"][key].reshape(shape3), attrs)
    for key, values in raw["bottom_track"].items():
        attrs = dict(_BOTTOM_TRACK[key])
        if key == "bt_velocity":
            attrs.update(long_name=f"bottom-track velocity in {frame} coordinates", coordinate_system=frame)
        # The bottom-track block has 4 beams: on `beam` when the profiles have 4.
        data[key] = (("time", "beam" if nb == 4 else "bt_beam"), values.reshape(nt, 4), attrs)
    diagnostics = list(raw["diagnostics"])
    attrs = {
        "Conventions": "CF-1.8",
        "source": os.fspath(path),
        "instrument": "Teledyne RDI ADCP (PD0)",
        **setup,
        "config_varies": list(raw["config_varies"]),
        "defects": [d["message"] for d in diagnostics if d["defect"]],
        "other_records": sum(1 for d in diagnostics if not d["defect"]),
        "bytes": raw["bytes"],
    }
    # Variables made here are taken as they are (no conversion pass in the
    # Dataset constructor): most of read_pd0's Python time otherwise.
    ds = xr.Dataset(
        data_vars={k: xr.Variable(*v) for k, v in data.items()},
        coords={k: xr.Variable(*v) for k, v in coords.items()},
        attrs=attrs,
    )
    return (ds, diagnostics) if dump else ds


def _override_list(overrides: dict):
    return [(key.replace("__", "."), value) for key, value in overrides.items()]


def _casts(casts):
    if casts is None:
        return None
    if isinstance(casts, str):
        return [casts]
    return [str(c) for c in casts]


def _attr(value):
    """A NetCDF attribute as netCDF readers give it: text, or a number for one value."""
    if isinstance(value, np.ndarray) and value.size == 1:
        return value[0]
    return value


def _dataset(raw: dict) -> xr.Dataset:
    """A NetCDF file's content (``_ladcp``'s dict) decoded as ``xarray.open_dataset`` would."""
    sizes = dict(raw["dims"])
    variables = {}
    for name, dims, attrs, values, is_char in raw["variables"]:
        shape = tuple(sizes[d] for d in dims)
        if is_char:
            values = values.view("S1")
        variables[name] = xr.Variable(dims, values.reshape(shape), {k: _attr(v) for k, v in attrs.items()})
    ds = xr.Dataset(variables, attrs={k: _attr(v) for k, v in raw["attrs"].items()})
    return xr.decode_cf(ds)


def _run(cruise_toml, casts, overrides, fit):
    raw = _ladcp.process(os.fspath(cruise_toml), _casts(casts), _override_list(overrides), fit)
    for cast, why in raw["failed"]:
        warnings.warn(f"cast {cast} failed: {why}", RuntimeWarning, stacklevel=3)
    if not raw["casts"] and raw["failed"]:
        cast, why = raw["failed"][0]
        err = InputError(f"every cast failed; cast {cast}: {why}")
        err.file, err.offset, err.line = None, None, None
        raise err
    out = {}
    for cast, data, defects in raw["casts"]:
        ds = _dataset(data)
        ds.attrs["input_defects"] = list(defects)
        out[cast] = ds
    return out, raw


def process(cruise_toml, casts=None, **overrides) -> dict:
    """``ladcp process`` in memory: {cast id: its NetCDF product as an ``xarray.Dataset``}.

    The datasets hold what ``nc/<cast>.nc`` holds (same variables,
    attributes and values, decoded as ``xarray.open_dataset`` decodes the
    file), plus the attribute ``input_defects`` (the cast log's defect
    lines). ``casts``: a cast id or a list of them (default all). A cast
    that fails is left out with a ``RuntimeWarning``; when every cast
    fails, :class:`InputError` is raised. See the module docstring for
    ``overrides``.
    """
    return _run(cruise_toml, casts, overrides, False)[0]


_HEADING_COLUMNS = [
    "cast", "a_deg", "b_deg", "amplitude_deg", "phase_deg", "err_before_m_s", "err_after_m_s",
    "n_compared", "group", "model", "sigma_a_deg", "sigma_b_deg", "flags", "applied", "why",
    "fitted_a_deg", "fitted_b_deg", "model_a_deg", "model_b_deg",
    "model_sigma_a_deg", "model_sigma_b_deg", "own_a_deg", "own_b_deg", "own_sigma_a_deg",
    "own_sigma_b_deg",
]


def heading(cruise_toml, casts=None, **overrides):
    """``ladcp heading`` in memory: ``(datasets, table)``.

    ``datasets`` as :func:`process` returns them, from the pass with the
    fitted heading correction applied (with the SADCP windows, comparisons
    and error fields); ``table`` is ``heading.csv`` as a
    ``pandas.DataFrame`` (same columns; missing numbers are NaN). The
    cruise needs a ``[sadcp]`` table (else :class:`ConfigError`).
    """
    out, raw = _run(cruise_toml, casts, overrides, True)
    table = pd.DataFrame({c: raw["heading"][c] for c in _HEADING_COLUMNS}, columns=_HEADING_COLUMNS)
    return out, table


def magnetic(lat: float, lon: float, date, alt_km: float = 0.0) -> dict:
    """IGRF-14 at ``lat``, ``lon`` (degrees) on ``date`` (``YYYY-MM-DD`` or a date/datetime).

    Keys: ``declination_deg``, ``inclination_deg``, ``horizontal_nT``,
    ``total_nT``, ``north_nT``, ``east_nT``, ``down_nT``,
    ``dip_pole_distance_km`` (as ``ladcp magnetic --json``), and
    ``dip_pole_lat_deg``, ``dip_pole_lon_deg``, ``decimal_year``. A bad
    date raises :class:`ConfigError`.
    """
    if hasattr(date, "isoformat"):
        date = date.isoformat()
    return dict(_ladcp.magnetic(float(lat), float(lon), str(date), float(alt_km)))
