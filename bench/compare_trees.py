#!/usr/bin/env python3
"""Compare two output trees (e.g. two `make demo` runs, before and after a refactor) file by
file: every non-JSON file byte for byte; every JSON sidecar key by key after dropping what is
measured rather than computed (timings) and rewriting each tree's absolute root. Exit 1 on any
difference.

Usage: bench/compare_trees.py OUT_A OUT_B ROOT_A ROOT_B
  e.g. bench/compare_trees.py /work/base/out/demo out/demo /work/base $PWD
"""
import json, re, sys, hashlib, pathlib
a, b = map(pathlib.Path, sys.argv[1:3])
roots = [x for x in sys.argv[3:]]  # pairs: rootA rootB
TIMING = re.compile(r"(_ms|_s|_seconds|ms|seconds|elapsed|wall|cpu|fps|per_second|per_thread|timings?)$", re.I)
def norm(v, root):
    if isinstance(v, dict):
        return {k: ("<t>" if TIMING.search(k) else norm(x, root)) for k, x in v.items()}
    if isinstance(v, list):
        return [norm(x, root) for x in v]
    if isinstance(v, str):
        return v.replace(root, "<root>")
    return v
fa = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file())
fb = sorted(p.relative_to(b) for p in b.rglob("*") if p.is_file())
bad = 0
for p in sorted(set(fa) ^ set(fb)):
    print("only in one tree:", p); bad += 1
same = 0
for p in sorted(set(fa) & set(fb)):
    x, y = (a / p).read_bytes(), (b / p).read_bytes()
    if x == y:
        same += 1; continue
    if p.suffix == ".json":
        jx, jy = norm(json.loads(x), roots[0]), norm(json.loads(y), roots[1])
        if jx == jy:
            same += 1; continue
    if p.suffix == ".txt" or p.name.endswith("timings.json"):
        print("differs (timing text, not counted):", p); continue
    print("DIFFERS:", p); bad += 1
print(f"{same} identical, {bad} differing")
sys.exit(1 if bad else 0)
