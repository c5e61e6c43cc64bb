#!/usr/bin/env python3
"""Table 1 of the README from `selftouch eval --json` output.

usage: eval-table.py LIVE.json OFFLINE.json [--outliers]

Cells are "live / offline" means over the take x avatar records of a group
(nulls skipped; "–" when the group has no value). Groups: all, each avatar
(ogre, child, man, woman), and take kinds semantic / self_contact / ground.
With --outliers, also prints the per-take egocentric records that miss the
issue's targets (live).
"""
import json
import sys

METRICS = [
    ("contact recall", "contact_recall", 1.0, 2),
    ("coarse recall", "contact_recall_coarse", 1.0, 2),
    ("penetration %", "penetration_ratio", 100.0, 1),
    ("deepest cm", "penetration_max_cm", 1.0, 1),
    ("jitter ratio", "jitter_ratio", 1.0, 2),
    ("foot skate cm/s", "foot_skate_cm_s", 1.0, 2),
]
METHODS = ["egocentric", "direct", "scaled-ik"]
GROUPS = [
    ("all", lambda r: True),
    ("ogre", lambda r: r["avatar"] == "ogre"),
    ("child", lambda r: r["avatar"] == "child"),
    ("man", lambda r: r["avatar"] == "man"),
    ("woman", lambda r: r["avatar"] == "woman"),
    ("semantic poses", lambda r: r["kind"] == "semantic"),
    ("self-contact poses", lambda r: r["kind"] == "self_contact"),
    ("ground contact", lambda r: r["kind"] == "ground"),
]


def mean(records, field):
    vals = [r[field] for r in records if r.get(field) is not None]
    return sum(vals) / len(vals) if vals else None


def cell(live, off, field, scale, prec):
    def f(v):
        return "–" if v is None else f"{v * scale:.{prec}f}"
    return f"{f(mean(live, field))} / {f(mean(off, field))}"


def main():
    live = json.load(open(sys.argv[1]))
    off = json.load(open(sys.argv[2]))
    head = "| metric · method (live / offline) | " + " | ".join(g for g, _ in GROUPS) + " |"
    print(head)
    print("|" + "---|" * (len(GROUPS) + 1))
    for label, field, scale, prec in METRICS:
        for m in METHODS:
            cells = []
            for _, sel in GROUPS:
                lv = [r for r in live if r["method"] == m and sel(r)]
                ov = [r for r in off if r["method"] == m and sel(r)]
                cells.append(cell(lv, ov, field, scale, prec))
            print(f"| {label} · {m} | " + " | ".join(cells) + " |")
    if "--outliers" in sys.argv:
        print()
        print("egocentric (live) records missing a target:")
        for r in live:
            if r["method"] != "egocentric":
                continue
            miss = []
            def chk(name, v, bad):
                if v is not None and bad(v):
                    miss.append(f"{name} {v:.3g}")
            chk("recall", r["contact_recall"], lambda v: v < 0.90)
            chk("coarse", r["contact_recall_coarse"], lambda v: v < 0.95)
            chk("pen%", None if r["penetration_ratio"] is None else 100 * r["penetration_ratio"], lambda v: v > 0.5)
            chk("pen_max_cm", r["penetration_max_cm"], lambda v: v > 1.0)
            chk("jitter", r["jitter_ratio"], lambda v: v > 1.1)
            chk("skate", r["foot_skate_cm_s"], lambda v: v > 1.0)
            if miss:
                print(f"- {r['take']} on {r['avatar']}: " + ", ".join(miss))


if __name__ == "__main__":
    main()
