#!/usr/bin/env python3
"""Read a `wavelet-encode --packed` transport with scipy and numpy only, and check it against
the float32 CSR of the same encoding (the same flags without --packed).

The packed .npz is scipy's CSR layout with narrower dtypes: `indices` <u2, `data` |i1 (the
quantisation levels), `indptr`, `shape`, `format` = b'csr', plus `row_step` <f4 (rows,) or
(rows, G) and, for G > 1, `col_group` |u1 (each column's step group, its wavelet level).
scipy.sparse.load_npz reads the levels; value = level * row_step[row, col_group[col]].

usage: packed_scipy.py PACKED.npz [PLAIN.npz]
"""
import sys

import numpy as np
import scipy.sparse


def load_packed(path):
    levels = scipy.sparse.load_npz(path).tocsr()
    z = np.load(path)
    step = z["row_step"].astype(np.float32)
    rows = np.repeat(np.arange(levels.shape[0]), np.diff(levels.indptr))
    if step.ndim == 1:  # one step per row
        return (scipy.sparse.diags(step) @ levels.astype(np.float32)).tocsr()
    group = z["col_group"][levels.indices]
    data = levels.data.astype(np.float32) * step[rows, group]
    return scipy.sparse.csr_matrix((data, levels.indices, levels.indptr), shape=levels.shape)


def main():
    m = load_packed(sys.argv[1])
    print(f"{sys.argv[1]}: {m.shape[0]} x {m.shape[1]}, nnz {m.nnz}, dtype {m.dtype}")
    if len(sys.argv) > 2:
        plain = scipy.sparse.load_npz(sys.argv[2]).tocsr()
        diff = abs(m - plain).max()
        print(f"max |packed - plain| = {diff}")
        sys.exit(0 if diff == 0 else 1)


if __name__ == "__main__":
    main()
