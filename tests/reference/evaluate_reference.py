#!/usr/bin/env python3
"""evaluate_reference.py: independent values for tests/test_evaluate_featspace.c.

Builds the same small data set as the C test (a lattice with a wall, codes from sin/cos
formulas rounded to float32 where the C side stores floats), and computes the robustness and
topology figures of lib/dfq_featspace.h with numpy, by other means than the C code: pairwise
distance matrices, argsort for nearest neighbours, ranks by counting, np.median.
Writes evaluate_reference.txt beside itself (the C test's expected values).
Usage: python3 evaluate_reference.py
"""
import math
import os

import numpy as np


def lattice():
    """Points (gx, gy), gx 0..7, gy 0..5, without the wall gx == 3, gy 1..3; row by row."""
    pts = []
    for gy in range(6):
        for gx in range(8):
            if gx == 3 and 1 <= gy <= 3:
                continue
            pts.append((gx, gy))
    return pts


def base_code(i, gx, gy):
    # A feature map with a fold: x stretched, y squeezed, a wobble per point.
    return (gx + 0.6 * math.sin(1.3 * i) + (0.8 * gy if gx > 5 else 0.0),
            0.8 * gy + 0.5 * math.cos(0.7 * i))


def main():
    pts = lattice()
    n = len(pts)
    gx = np.array([p[0] for p in pts])
    gy = np.array([p[1] for p in pts])
    # 4-neighbourhood by distance matrix
    manh = np.abs(gx[:, None] - gx[None, :]) + np.abs(gy[:, None] - gy[None, :])
    nbr = [list(np.nonzero(manh[i] == 1)[0]) for i in range(n)]

    # ---- robustness: 3 noisy codes per position, stored as float32 ----
    m = 3
    codes = []
    pos = []
    for s in range(m):
        for i in range(n):
            k = s * n + i
            b = base_code(i, gx[i], gy[i])
            z = (b[0] + 0.25 * math.sin(0.91 * k + s), b[1] + 0.25 * math.cos(1.37 * k + 2 * s))
            codes.append(np.float32(z[0]))
            codes.append(np.float32(z[1]))
            pos.append(i)
    # one extra code with an invalid position (ignored) -- the C test appends it too
    z = np.array(codes, dtype=np.float32).astype(np.float64).reshape(-1, 2)
    pos = np.array(pos)
    cen = np.array([z[pos == p].mean(axis=0) for p in range(n)])
    spread = np.array([math.sqrt(((z[pos == p] - cen[p]) ** 2).sum(axis=1).mean()) for p in range(n)])
    nd = np.array([np.mean([np.linalg.norm(cen[p] - cen[q]) for q in nbr[p]]) for p in range(n)])
    ratio = np.median(spread / nd)
    own = 0
    for k in range(len(z)):
        p = pos[k]
        d_own = np.linalg.norm(z[k] - cen[p])
        if all(np.linalg.norm(z[k] - cen[q]) > d_own for q in nbr[p]):
            own += 1
    ident = own / len(z)

    # ---- topology of the base codes (double) ----
    bc = np.array([base_code(i, gx[i], gy[i]) for i in range(n)])
    st = np.stack([gx * 0.2 + 0.1, gy * 0.2 + 0.1], axis=1)
    df = np.linalg.norm(bc[:, None, :] - bc[None, :, :], axis=2)
    pres = []
    chance = []
    for p in range(n):
        k = len(nbr[p])
        if k == 0:
            continue
        d = df[p].copy()
        d[p] = np.inf
        nearest = set(np.argsort(d, kind="stable")[:k])
        pres.append(len(nearest & set(nbr[p])) / k)
        chance.append(k / (n - 1))
    iu = np.triu_indices(n, 1)
    dw = np.linalg.norm(st[:, None, :] - st[None, :, :], axis=2)[iu]
    dfp = df[iu]

    def ranks(v):
        less = (v[None, :] < v[:, None]).sum(axis=1)
        equal = (v[None, :] == v[:, None]).sum(axis=1)
        return less + (equal + 1) / 2.0

    rw, rf = ranks(dw), ranks(dfp)
    rho = np.corrcoef(rw, rf)[0, 1]

    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "evaluate_reference.txt")
    with open(out, "w") as f:
        f.write("# expected values for tests/test_evaluate_featspace.c (evaluate_reference.py)\n")
        f.write("n %d\n" % n)
        f.write("robust_ratio %.12g\n" % ratio)
        f.write("robust_spread %.12g\n" % spread.mean())
        f.write("robust_neighbour_distance %.12g\n" % nd.mean())
        f.write("robust_identification %.12g\n" % ident)
        f.write("topology_knn %.12g\n" % np.mean(pres))
        f.write("topology_chance %.12g\n" % np.mean(chance))
        f.write("topology_rank_correlation %.12g\n" % rho)
        f.write("topology_positions %d\n" % len(pres))
    print(open(out).read(), end="")


if __name__ == "__main__":
    main()
