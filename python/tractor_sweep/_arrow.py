"""Typed columns from the native module as a pyarrow Table (no copy of the
numeric buffers, no text formatting)."""

import pyarrow as pa

_TYPES = {"f64": pa.float64(), "i64": pa.int64(), "bool": pa.bool_()}


def table(columns):
    names, arrays = [], []
    for name, kind, n, data, valid in columns:
        if kind == "str":
            arr = pa.array(data, type=pa.string())
        else:
            vbuf = None if valid is None else pa.py_buffer(valid)
            arr = pa.Array.from_buffers(_TYPES[kind], n, [vbuf, pa.py_buffer(data)])
        names.append(name)
        arrays.append(arr)
    return pa.Table.from_arrays(arrays, names=names)
