#!/usr/bin/env python3
"""Copies a simulated mission folder and damages it the way real dives are
damaged, at random but reproducibly (a seed), for scripts/bench-damage.sh:

- a fraction of the image frames: cut to half their size, black (every pixel
  0, via gdal_translate), or missing (the pair has no partner);
- a fraction of the records of each raw navigation log: NMEA attitude
  sentences with a NaN, empty or out-of-range field (checksum made right), depth
  records out of range or empty, PD0 ensembles with a corrupted byte, and one
  position fix moved by about 550 m (a jump).

Prints one line per damaged item ("KIND PATH[:LINE]"), which the benchmark
checks against the report.
Usage: damage-survey.py SRC DST [--seed N] [--frames 0.01] [--records 0.005]
"""
import argparse
import os
import random
import shutil
import subprocess


def nmea_checksum(body):
    c = 0
    for ch in body[1:]:
        c ^= ord(ch)
    return "%s*%02X" % (body, c)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("src")
    ap.add_argument("dst")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--frames", type=float, default=0.01)
    ap.add_argument("--records", type=float, default=0.005)
    a = ap.parse_args()
    rng = random.Random(a.seed)
    if os.path.exists(a.dst):
        shutil.rmtree(a.dst)
    shutil.copytree(a.src, a.dst, symlinks=False)
    images = os.path.join(a.dst, "images")
    index = os.path.join(images, "index.csv")
    rows = open(index).read().splitlines()
    frames = [(line, side) for line in range(2, len(rows) + 1) for side in (1, 2)]
    n = max(1, round(a.frames * len(frames)))
    kinds = ["truncated", "black", "missing"]
    used_lines = set()
    picked = []
    for line, side in rng.sample(frames, len(frames)):
        if line in used_lines:
            continue  # one damaged frame per pair
        used_lines.add(line)
        picked.append((line, side))
        if len(picked) == n:
            break
    for k, (line, side) in enumerate(sorted(picked)):
        name = rows[line - 1].split(",")[side]
        path = os.path.join(images, name)
        kind = kinds[k % len(kinds)]
        if kind == "truncated":
            data = open(path, "rb").read()
            open(path, "wb").write(data[: len(data) // 2])
        elif kind == "black":
            tmp = path + ".black.png"
            subprocess.run(["gdal_translate", "-q", "--config", "GDAL_PAM_ENABLED", "NO", "-of", "PNG",
                            "-scale", "0", "65535", "0", "0", path, tmp], check=True)
            os.replace(tmp, path)
        else:
            os.remove(path)
        print("frame-%s %s:%d %s" % (kind, index, line, path))

    raw = os.path.join(a.dst, "nav", "raw")
    # Attitude: NaN, empty or out-of-range fields with a valid checksum.
    att = os.path.join(raw, "attitude.nmea")
    lines = open(att).read().splitlines()
    candidates = [i for i, l in enumerate(lines) if l.startswith("$PASHR")]
    for k, i in enumerate(sorted(rng.sample(candidates, max(1, round(a.records * len(candidates)))))):
        fields = lines[i][: lines[i].rfind("*")].split(",")
        field, value = [(4, "nan"), (2, ""), (2, "999.99"), (5, "+1e308")][k % 4]
        fields[field] = value
        lines[i] = nmea_checksum(",".join(fields))
        print("record-attitude %s:%d" % (att, i + 1))
    open(att, "w").write("\r\n".join(lines) + "\r\n")
    # Depth: out of range or empty.
    depth = os.path.join(raw, "depth.csv")
    lines = open(depth).read().splitlines()
    for k, i in enumerate(sorted(rng.sample(range(1, len(lines)), max(1, round(a.records * (len(lines) - 1)))))):
        t = lines[i].split(",")[0]
        lines[i] = t + "," + ("1e30" if k % 2 == 0 else "")
        print("record-depth %s:%d" % (depth, i + 1))
    open(depth, "w").write("\n".join(lines) + "\n")
    # DVL: a corrupted byte inside an ensemble (its checksum fails).
    dvl = os.path.join(raw, "dvl.pd0")
    data = bytearray(open(dvl, "rb").read())
    starts = [i for i in range(len(data) - 1) if data[i] == 0x7F and data[i + 1] == 0x7F]
    for s in sorted(rng.sample(starts, max(1, round(a.records * len(starts))))):
        size = data[s + 2] | (data[s + 3] << 8)
        at = s + 6 + rng.randrange(max(1, size - 8))
        data[at] ^= 0x5A
        print("record-dvl %s: byte %d" % (dvl, s))
    open(dvl, "wb").write(bytes(data))
    # A fix moved by 0.005 deg of latitude (about 550 m): a jump the gate must reject.
    fixes = os.path.join(a.dst, "nav", "usbl.csv")
    lines = open(fixes).read().splitlines()
    i = rng.randrange(1, len(lines))
    f = lines[i].split(",")
    f[1] = "%.10f" % (float(f[1]) + 0.005)
    lines[i] = ",".join(f)
    open(fixes, "w").write("\n".join(lines) + "\n")
    print("record-fix %s:%d" % (fixes, i + 1))


if __name__ == "__main__":
    main()
