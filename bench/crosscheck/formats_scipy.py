#!/usr/bin/env python3
"""Cross-check relume's .npy/.npz against numpy and scipy, in both directions.

1. `formats_crosscheck write` (formats/examples/formats_crosscheck.rs) writes relume files;
   numpy.load and scipy.sparse.load_npz must read them back to the expected values.
2. This script writes files with numpy.save / numpy.savez[_compressed] / scipy.sparse.save_npz
   (compressed and stored, int32 and int64 indices, float64 data, a csc matrix, a Fortran
   array, a truncated file); `formats_crosscheck read` must read or refuse each one.

Both sides compute the expected values from the same formulas (`value`, `csr_entry`).
Needs numpy and scipy (`pip install numpy scipy`); never a requirement of the Rust tests.

    python3 bench/crosscheck/formats_scipy.py            # from the repository root
"""
import os
import subprocess
import sys
import tempfile

import numpy as np
import scipy
import scipy.sparse

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
EXAMPLE = ["cargo", "run", "--quiet", "--profile", "ci", "-p", "relume-formats",
           "--example", "formats_crosscheck", "--"]


def value(n):
    """Element i of every test array (mirrors `value` in the Rust example)."""
    return (np.arange(n, dtype=np.int64) * 37) % 251 - 125


def arr(shape, dtype, f=lambda v: v):
    n = int(np.prod(shape, dtype=np.int64))
    return f(value(n)).astype(dtype).reshape(shape)


def csr_example():
    rows, cols = 20, 15
    dense = np.zeros((rows, cols), dtype=np.float32)
    for r in range(rows):
        for c in range(cols):
            if (7 * r + 3 * c) % 5 == 0:
                dense[r, c] = r * 100.0 + c + 0.5
    return scipy.sparse.csr_matrix(dense)


FAILURES = []


def check(name, ok, detail=""):
    print(("ok  " if ok else "FAIL"), name, detail)
    if not ok:
        FAILURES.append(name)


def same(name, found, expected):
    ok = found.dtype == expected.dtype and found.shape == expected.shape and np.array_equal(found, expected)
    check(name, ok, "" if ok else f"found {found.dtype}{found.shape} {found!r}")


def check_relume_files(d):
    quarter = lambda v: v * 0.25
    same("f32_2d.npy", np.load(f"{d}/f32_2d.npy"), arr((5, 7), "<f4", quarter))
    same("f64_1d.npy", np.load(f"{d}/f64_1d.npy"), arr((11,), "<f8", quarter))
    same("f64_0d.npy", np.load(f"{d}/f64_0d.npy"), arr((), "<f8", quarter))
    same("i32_3d.npy", np.load(f"{d}/i32_3d.npy"), arr((2, 3, 4), "<i4"))
    same("i64_1d.npy", np.load(f"{d}/i64_1d.npy"), arr((9,), "<i8", lambda v: v * 1_000_000_007))
    same("u32_2d.npy", np.load(f"{d}/u32_2d.npy"), arr((3, 3), "<u4", lambda v: (v + 125) * 16_777_259))
    same("u8_1d.npy", np.load(f"{d}/u8_1d.npy"), arr((13,), "|u1", lambda v: v + 125))
    same("f32_empty.npy", np.load(f"{d}/f32_empty.npy"), np.zeros((0, 4), "<f4"))
    same("streamed.npy", np.load(f"{d}/streamed.npy"), arr((64, 33), "<f4", quarter))
    # Memory-mapping needs the header padded to numpy's alignment.
    mm = np.load(f"{d}/streamed.npy", mmap_mode="r")
    check("streamed.npy memory-maps at a 64-byte offset", mm.offset % 64 == 0, f"offset {mm.offset}")
    # Same header size as numpy's own for the same array (data at the same offset).
    np.save(f"{d}/numpy_f32_2d.npy", arr((5, 7), "<f4", quarter))
    check("f32_2d.npy is as long as numpy's", os.path.getsize(f"{d}/f32_2d.npy") == os.path.getsize(f"{d}/numpy_f32_2d.npy"))

    m = scipy.sparse.load_npz(f"{d}/csr.npz")
    expected = csr_example()
    check("csr.npz loads as csr", m.format == "csr", m.format)
    check("csr.npz values", m.shape == expected.shape and (m != expected).nnz == 0)
    check("csr.npz canonical", m.has_canonical_format)
    with np.load(f"{d}/csr.npz") as z:
        check("csr.npz members", sorted(z.files) == ["data", "format", "indices", "indptr", "shape"], z.files)
        check("csr.npz dtypes",
              (z["indices"].dtype, z["indptr"].dtype, z["data"].dtype, z["shape"].dtype, z["format"].dtype)
              == (np.dtype("<i4"), np.dtype("<i4"), np.dtype("<f4"), np.dtype("<i8"), np.dtype("S3")))
        check("csr.npz format", z["format"].shape == () and z["format"].item() == b"csr")
    with np.load(f"{d}/bundle.npz") as z:
        same("bundle.npz:weights", z["weights"], arr((4, 2), "<f4", quarter))
        same("bundle.npz:labels", z["labels"], arr((6,), "<u4", lambda v: v + 125))
        check("bundle.npz:name", z["name"].item() == b"relume")


def write_numpy_files(d):
    quarter = lambda v: v * 0.25
    np.save(f"{d}/py_f32_2d.npy", arr((5, 7), "<f4", quarter))
    np.save(f"{d}/py_f64_0d.npy", arr((), "<f8", quarter))
    np.save(f"{d}/py_f64_1d.npy", arr((11,), "<f8", quarter))
    np.save(f"{d}/py_i32_3d.npy", arr((2, 3, 4), "<i4"))
    np.save(f"{d}/py_i64_1d.npy", arr((9,), "<i8", lambda v: v * 1_000_000_007))
    np.save(f"{d}/py_u32_2d.npy", arr((3, 3), "<u4", lambda v: (v + 125) * 16_777_259))
    np.save(f"{d}/py_u8_1d.npy", arr((13,), "|u1", lambda v: v + 125))
    np.save(f"{d}/py_matrix.npy", arr((64, 33), "<f4", quarter))
    np.save(f"{d}/py_fortran.npy", np.asfortranarray(arr((4, 3), "<f4")))
    np.save(f"{d}/py_f64_matrix.npy", arr((4, 3), "<f8"))
    np.save(f"{d}/py_truncated.npy", arr((8, 8), "<f4"))
    with open(f"{d}/py_truncated.npy", "r+b") as f:
        f.truncate(os.path.getsize(f"{d}/py_truncated.npy") - 10)

    m = csr_example()
    scipy.sparse.save_npz(f"{d}/py_csr_compressed.npz", m, compressed=True)
    scipy.sparse.save_npz(f"{d}/py_csr_stored.npz", m, compressed=False)
    wide = m.copy()
    wide.indices = wide.indices.astype(np.int64)
    wide.indptr = wide.indptr.astype(np.int64)
    scipy.sparse.save_npz(f"{d}/py_csr_int64.npz", wide)
    with np.load(f"{d}/py_csr_int64.npz") as z:
        check("py_csr_int64.npz really has int64 indices", z["indices"].dtype == np.int64, str(z["indices"].dtype))
    scipy.sparse.save_npz(f"{d}/py_csr_f64.npz", m.astype(np.float64))
    scipy.sparse.save_npz(f"{d}/py_csc.npz", m.tocsc())
    np.savez(f"{d}/py_bundle.npz", weights=arr((4, 2), "<f4", quarter), name=np.array(b"numpy"),
             title=np.array("ščť"))


def run(args):
    print("$", " ".join(args))
    return subprocess.run(args, cwd=ROOT).returncode


def main():
    print(f"numpy {np.__version__}, scipy {scipy.__version__}")
    with tempfile.TemporaryDirectory() as tmp:
        rs, py = os.path.join(tmp, "relume"), os.path.join(tmp, "numpy")
        os.makedirs(rs)
        os.makedirs(py)
        if run(EXAMPLE + ["write", rs]) != 0:
            FAILURES.append("relume write")
        else:
            check_relume_files(rs)
        write_numpy_files(py)
        if run(EXAMPLE + ["read", py]) != 0:
            FAILURES.append("relume read")
    if FAILURES:
        print(f"cross-check FAILED: {', '.join(FAILURES)}")
        sys.exit(1)
    print("cross-check passed: numpy/scipy read relume's files and relume reads theirs")


if __name__ == "__main__":
    main()
