"""Independent check of a sweep directory's sweep.parquet against its sweep.csv, with
pyarrow (not the twin's own reader): same column names in the same order, the column
types given on the command line, and every value equal to its CSV cell (an empty cell
is null in a number column). Usage: python3 sweep_parquet_check.py DIR name=type,...
Prints "ok <rows> rows <types>" on success."""
import csv
import sys

import pyarrow.parquet as pq

d = sys.argv[1]
expect = dict(kv.split("=") for kv in sys.argv[2].split(",")) if len(sys.argv) > 2 else {}
t = pq.read_table(f"{d}/sweep.parquet")
with open(f"{d}/sweep.csv", newline="") as f:
    rows = list(csv.reader(f))
header, body = rows[0], rows[1:]
assert t.column_names == header, (t.column_names, header)
assert t.num_rows == len(body), (t.num_rows, len(body))
types = {f.name: str(f.type) for f in t.schema}
for name, ty in expect.items():
    assert types[name] == ty, (name, types[name], ty)
cols = t.to_pydict()
for name in header:
    ty = types[name]
    for i, r in enumerate(body):
        cell, v = r[header.index(name)], cols[name][i]
        if cell == "" and ty in ("int64", "double", "bool"):
            assert v is None, (name, i, v)
        elif ty == "int64":
            assert v == int(cell), (name, i, v, cell)
        elif ty == "double":
            assert v == float(cell), (name, i, v, cell)
        elif ty == "bool":
            assert v == (cell == "true"), (name, i, v, cell)
        else:
            assert ty == "string" and v == cell, (name, i, ty, v, cell)
print(f"ok {t.num_rows} rows " + ",".join(f"{n}={types[n]}" for n in header))
