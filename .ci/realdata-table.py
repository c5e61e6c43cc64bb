#!/usr/bin/env python3
"""The README's real-data tables from `selftouch eval --json` output.

usage: realdata-table.py EVAL.json [EVAL2.json ...]

Records of every file are pooled (e.g. ../shared/data/takes on avatars/ and
on wild/avatars/). Prints three Markdown tables: the means over all records,
per avatar and per take, egocentric against direct ("ego / direct" per
cell; nulls skipped; "–" when a group has no value). Metrics: penetration
(hand and forearm vertices inside the body, %), jitter ratio (output over
input), foot skate (cm/s), pose distortion (degrees against the input's
canonical rotations), contact recall.
"""
import json
import sys
from collections import defaultdict

METRICS = [
    ("penetration %", "penetration_ratio", 100.0, 1),
    ("jitter ratio", "jitter_ratio", 1.0, 2),
    ("skate cm/s", "foot_skate_cm_s", 1.0, 1),
    ("distortion °", "distortion_deg", 1.0, 1),
    ("recall", "contact_recall", 1.0, 2),
]


def mean(values):
    v = [x for x in values if x is not None]
    return sum(v) / len(v) if v else None


def cell(ego, direct, scale, digits):
    f = lambda x: "–" if x is None else f"{x * scale:.{digits}f}"
    return f"{f(ego)} / {f(direct)}"


def table(title, key, records):
    groups = defaultdict(lambda: defaultdict(list))
    for r in records:
        groups[key(r)][r["method"]].append(r)
    print(f"| {title} | records | " + " | ".join(m[0] for m in METRICS) + " |")
    print("|---|---|" + "---|" * len(METRICS))
    for g in sorted(groups):
        ego, direct = groups[g]["egocentric"], groups[g]["direct"]
        cells = [
            cell(mean([r[m] for r in ego]), mean([r[m] for r in direct]), s, d)
            for _, m, s, d in METRICS
        ]
        print(f"| {g} | {len(ego)} | " + " | ".join(cells) + " |")
    print()


def main():
    records = []
    for path in sys.argv[1:]:
        with open(path) as f:
            records.extend(json.load(f))
    records = [r for r in records if not r.get("offline")]
    table("all", lambda r: "all", records)
    table("avatar", lambda r: r["avatar"], records)
    table("take", lambda r: r["take"], records)


if __name__ == "__main__":
    main()
