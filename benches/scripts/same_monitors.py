#!/usr/bin/env python3
"""Exit 0 when two monitors.csv files hold the same values, byte for byte, in every
column both have (a binary may add a monitor the other lacks: those columns are named on
stderr and not compared); exit 1 otherwise.

    benches/scripts/same_monitors.py a/monitors.csv b/monitors.csv
"""
import csv
import sys


def columns(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    return {name: [row[k] for row in body] for k, name in enumerate(header)}, len(body)


a, rows_a = columns(sys.argv[1])
b, rows_b = columns(sys.argv[2])
only = sorted(set(a) ^ set(b))
if only:
    print(f"  (columns in one file only, not compared: {', '.join(only)})", file=sys.stderr)
same = rows_a == rows_b and all(a[name] == b[name] for name in set(a) & set(b))
sys.exit(0 if same else 1)
