"""Are two results folders the same run? Every file is compared by content, timings aside.

    python benchmarks/tools/compare_runs.py FOLDER_A FOLDER_B

JSON files are compared with wall-clock fields dropped (``seconds``, ``wall_seconds``, ...),
HDF5 datasets and attributes value by value, checkpoints (``*.pt``) tensor by tensor, JSONL
audit logs line by line, Markdown reports line by line but for their compute line, other files
byte for byte. PNG plots and the critic's answer cache are skipped (plot metadata; cache files
are keyed by content). Paths inside files are compared as written, so run both into the same
folder name. Exit 1 on any difference; each is named.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import h5py
import numpy as np
import torch

TIMING_KEYS = {"seconds", "wall_seconds", "compute_seconds", "started", "load_seconds", "seconds_per_correction",
               "time"}


def _strip(value):
    if isinstance(value, dict):
        return {k: _strip(v) for k, v in value.items() if k not in TIMING_KEYS}
    if isinstance(value, list):
        return [_strip(v) for v in value]
    return value


def _h5(a: Path, b: Path) -> list[str]:
    problems: list[str] = []
    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        def walk(ga, gb, where: str) -> None:
            if set(ga.attrs) != set(gb.attrs):
                problems.append(f"{where}: attrs {sorted(ga.attrs)} vs {sorted(gb.attrs)}")
            for key in set(ga.attrs) & set(gb.attrs):
                va, vb = ga.attrs[key], gb.attrs[key]
                if isinstance(va, (str, bytes)) and str(va).startswith("{"):
                    va, vb = _strip(json.loads(va)), _strip(json.loads(vb))
                if not np.array_equal(np.asarray(va, dtype=object), np.asarray(vb, dtype=object)):
                    problems.append(f"{where}@{key} differs")
            if isinstance(ga, h5py.Dataset):
                if not np.array_equal(ga[()], gb[()]):
                    problems.append(f"{where} differs")
                return
            if set(ga) != set(gb):
                problems.append(f"{where}: members {sorted(ga)} vs {sorted(gb)}")
            for key in sorted(set(ga) & set(gb)):
                walk(ga[key], gb[key], f"{where}/{key}")

        walk(fa, fb, a.name)
    return problems


def _pt(a: Path, b: Path) -> list[str]:
    pa, pb = torch.load(a, weights_only=True), torch.load(b, weights_only=True)
    sa, sb = pa["state_dict"], pb["state_dict"]
    if set(sa) != set(sb):
        return [f"{a.name}: parameters differ in name"]
    return [f"{a.name}: {k} differs" for k in sa if not torch.equal(sa[k], sb[k])]


def compare(root_a: Path, root_b: Path) -> tuple[list[str], int]:
    files_a = {p.relative_to(root_a) for p in root_a.rglob("*") if p.is_file()}
    files_b = {p.relative_to(root_b) for p in root_b.rglob("*") if p.is_file()}
    problems = [f"only in {root_a}: {p}" for p in sorted(files_a - files_b)]
    problems += [f"only in {root_b}: {p}" for p in sorted(files_b - files_a)]
    compared = 0
    for rel in sorted(files_a & files_b):
        a, b = root_a / rel, root_b / rel
        if rel.suffix == ".png" or "critic_cache" in rel.parts:
            continue  # plot metadata; the cache's files are keyed by content already
        compared += 1
        if rel.suffix == ".json":
            if _strip(json.loads(a.read_text())) != _strip(json.loads(b.read_text())):
                problems.append(f"{rel}: content differs")
        elif rel.suffix == ".jsonl":
            la = [_strip(json.loads(x)) for x in a.read_text().splitlines()]
            lb = [_strip(json.loads(x)) for x in b.read_text().splitlines()]
            if la != lb:
                problems.append(f"{rel}: lines differ")
        elif rel.suffix == ".hdf5":
            problems += [f"{rel}: {p}" for p in _h5(a, b)]
        elif rel.suffix == ".pt":
            problems += [f"{rel}: {p}" for p in _pt(a, b)]
        elif rel.suffix == ".md":  # the report's compute line is wall-clock time
            la = [x for x in a.read_text().splitlines() if not x.startswith("Compute")]
            if la != [x for x in b.read_text().splitlines() if not x.startswith("Compute")]:
                problems.append(f"{rel}: text differs")
        elif a.read_bytes() != b.read_bytes():
            problems.append(f"{rel}: bytes differ")
    return problems, compared


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("a", type=Path)
    parser.add_argument("b", type=Path)
    args = parser.parse_args()
    problems, compared = compare(args.a, args.b)
    for problem in problems:
        print(problem)
    print(f"{compared} files compared, {len(problems)} differences")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
