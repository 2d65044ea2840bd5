"""Packs a simulated data set for a GPU node: what training and generation read, xz-compressed.

usage: pack.py DATA OUT.tar.xz

Training and validation sequences keep their IMU pair, test sequences their low-cost IMU;
each meta.toml loses the tables of the files left behind (the sequence reader checks that
every file it names exists). A 60 s excerpt of the first test sequence goes along as
`excerpt/`: its virtual IMU is small enough to bring back and compare on the CPU machine.
"""

import io
import pathlib
import re
import sys
import tarfile
import tomllib

EXCERPT_ROWS = 12000  # 60 s at 200 Hz
HEADER = re.compile(r"^\[\[?[A-Za-z0-9_.]+\]\]?\s*$")
FILE_KEY = re.compile(r'^file = "(.*)"')


def trim_meta(text, present):
    """meta.toml without the [[imu]], [gnss] and [truth] tables naming files not in `present`."""
    blocks, cur = [], []
    for line in text.splitlines(keepends=True):
        if HEADER.match(line) and cur:
            blocks.append(cur)
            cur = []
        cur.append(line)
    blocks.append(cur)
    kept = []
    for b in blocks:
        files = [m.group(1) for m in map(FILE_KEY.match, b) if m]
        if b[0].strip() in ("[[imu]]", "[gnss]", "[truth]") and files and files[0] not in present:
            continue
        kept.append("".join(b))
    return "".join(kept)


def imu_files(meta_text, roles):
    """The files of the IMUs with these roles, in that order, as meta.toml names them."""
    by_role = {e["role"]: e["file"] for e in tomllib.loads(meta_text).get("imu", [])}
    missing = [r for r in roles if r not in by_role]
    if missing:
        raise SystemExit(f"pack.py: meta.toml has no IMU of role {', '.join(missing)}")
    return [by_role[r] for r in roles]


def add_text(tar, name, text):
    data = text.encode()
    info = tarfile.TarInfo(name)
    info.size = len(data)
    tar.addfile(info, io.BytesIO(data))


def main():
    data, out = pathlib.Path(sys.argv[1]), sys.argv[2]
    tests = sorted((data / "test").glob("*"))
    if not tests:
        sys.exit(f"pack.py: {data}/test holds no sequence")
    with tarfile.open(out, "w:xz", preset=6) as tar:
        for split in ("train", "val", "test"):
            for seq in sorted((data / split).glob("*")):
                meta = (seq / "meta.toml").read_text()
                roles = ["lowcost", "reference"] if split != "test" else ["lowcost"]
                files = imu_files(meta, roles)
                for f in files:
                    tar.add(seq / f, arcname=f"data/{split}/{seq.name}/{f}")
                add_text(tar, f"data/{split}/{seq.name}/meta.toml", trim_meta(meta, set(files)))
        meta = (tests[0] / "meta.toml").read_text()
        [low] = imu_files(meta, ["lowcost"])
        with open(tests[0] / low) as f:
            head = "".join(line for _, line in zip(range(EXCERPT_ROWS + 1), f))
        add_text(tar, f"excerpt/{low}", head)
        add_text(tar, "excerpt/meta.toml", trim_meta(meta, {low}))


if __name__ == "__main__":
    main()
