#!/usr/bin/env python3
"""The cruise NetCDF as an xarray user opens it: `cast` is a string index,
so `ds.sel(cast=...)` picks one profile with its per-cast coordinates.

Usage: xarray_check.py CRUISE.nc CAST_ID
"""
import sys

import xarray as xr

path, cast = sys.argv[1], sys.argv[2]
ds = xr.open_dataset(path)
assert ds["cast"].dtype == object, f"cast is {ds['cast'].dtype}, not strings"
one = ds.sel(cast=cast)
assert str(one["cast"].values) == cast, one["cast"].values
assert one["u"].dims == ("depth",), one["u"].dims
assert "max_depth" in one.coords, list(one.coords)
assert int(one["n_samples"].max()) > 0
print(f"{path}: sel(cast={cast!r}) gives {one['u'].count().item()} depths of u, "
      f"max depth {float(one['max_depth']):.0f} m")
