#!/usr/bin/env python3
"""Independent reference for tests/test_fqi.c: Fitted Q-Iteration written from the
definitions in plain Python (no code shared with lib/), on deterministic data sets.

Data set D1 ("coverage"): for every free non-goal cell (col, row) of the maze of docs/world.md
section 2, every offset (ox, oy) in {0.2, 0.5, 0.8}^2 (ox fastest, then oy), every action
(N, S, E, W = 0..3): s = (col + ox, row + oy), s' = one move, r = -1, terminal iff s' is in
the goal. Cells in row-major order (row 0 first, then by column). Features z = (x, y) as
float32 (or a warp of them, below). 1080 transitions.

FQI: parameters theta[cell * 4 + a], the mean of r + gamma * max_a' Q(z', a') over the
transitions of (cell, a); a (cell, a) that no transition hit reads the nearest hit cell of
action a (breadth-first search over face-adjacent cells, ties to the lowest cell index);
iterate from 0 until max |change| <= tol; count the iterations (the converging one included).

Kernel averager (Ormoneit & Sen): each transition t is a support point (z_t, a_t) with
theta[t]; Q(z, a) = sum of w * theta over the max_neighbours nearest support points of
action a within cutoff * b (ties: lower index), w proportional to
exp(-(d2 - d2_min) / (2 b^2)); if none is within the cutoff, the nearest one, weight 1.

Output: fqi_reference.txt beside this script, values as repr() floats; test_fqi.c holds them.
"""
import math
import struct

WALLS = {(2, 0), (0, 1), (2, 1), (2, 2), (0, 5)}
GOAL = (4, 0)
MOVES = [(0, 1), (0, -1), (1, 0), (-1, 0)]  # N S E W


def f32(v):
    return struct.unpack("<f", struct.pack("<f", v))[0]


def free(c, r):
    return 0 <= c < 6 and 0 <= r < 6 and (c, r) not in WALLS


def step(x, y, a):
    c, r = math.floor(x), math.floor(y)
    dc, dr = MOVES[a]
    if free(c + dc, r + dr):
        x, y = x + dc, y + dr
    return x, y, (math.floor(x), math.floor(y)) == GOAL


def starts():
    out = []
    for r in range(6):
        for c in range(6):
            if free(c, r) and (c, r) != GOAL:
                out.append((c + 0.5, r + 0.5))
    return out


def dataset(feature):
    data = []  # (z, a, r, z', terminal)
    for r in range(6):
        for c in range(6):
            if not free(c, r) or (c, r) == GOAL:
                continue
            for oy in (0.2, 0.5, 0.8):
                for ox in (0.2, 0.5, 0.8):
                    x, y = c + ox, r + oy
                    for a in range(4):
                        xn, yn, term = step(x, y, a)
                        data.append((feature(x, y), a, -1.0, feature(xn, yn), term))
    return data


def identity(x, y):
    return (f32(x), f32(y))


def warp(x, y):
    return (f32((x + 0.35 * y + 0.04 * x * y) / 9.0), f32((y - 0.25 * x + 0.03 * x * x) / 7.0))


class Grid:
    def __init__(self, cells, lo, hi, actions=4):
        self.cells, self.lo, self.hi, self.A = cells, lo, hi, actions
        self.scale = [cells[i] / (hi[i] - lo[i]) for i in range(len(cells))]
        self.ncells = 1
        self.stride = []
        for n in cells:
            self.stride.append(self.ncells)
            self.ncells *= n

    def cell(self, z):
        idx = 0
        for i, v in enumerate(z):
            u = (v - self.lo[i]) * self.scale[i]
            if not u >= 0:
                k = 0
            elif u >= self.cells[i]:
                k = self.cells[i] - 1
            else:
                k = min(int(u), self.cells[i] - 1)
            idx += k * self.stride[i]
        return idx

    def sources(self, hit):
        """src[cell*A+a] for the fill rule (BFS in grid steps, ties to the lowest cell)."""
        A, C = self.A, self.ncells
        src = [None] * (C * A)
        for a in range(A):
            dist = [None] * C
            frontier = []
            for c in range(C):
                if hit[c * A + a]:
                    dist[c], src[c * A + a] = 0, c
                    frontier.append(c)
            level = 0
            while frontier:
                nxt = {}
                for u in frontier:
                    for i, n in enumerate(self.cells):
                        k = (u // self.stride[i]) % n
                        for d in (-1, 1):
                            if 0 <= k + d < n:
                                v = u + d * self.stride[i]
                                if dist[v] is None or (dist[v] == level + 1 and v in nxt):
                                    s = src[u * A + a]
                                    if v not in nxt or s < nxt[v]:
                                        nxt[v] = s
                                    dist[v] = level + 1
                for v, s in nxt.items():
                    src[v * A + a] = s
                frontier = sorted(nxt)
                level += 1
            for c in range(C):
                if src[c * A + a] is not None:
                    src[c * A + a] = src[c * A + a] * A + a
        return src


def grid_fqi(data, grid, gamma, tol, init=None, max_it=100000):
    A = grid.A
    P = grid.ncells * A
    groups = {}
    for t, (z, a, r, zn, term) in enumerate(data):
        groups.setdefault(grid.cell(z) * A + a, []).append(t)
    hit = [p in groups for p in range(P)]
    src = grid.sources(hit)
    succ = [None if term else grid.cell(zn) for (z, a, r, zn, term) in data]
    theta = [0.0] * P if init is None else list(init)

    def value(cell, th):
        return max(th[src[cell * A + a]] for a in range(A))

    it = 0
    while True:
        it += 1
        vcache = {}
        new = {}
        for p, ts in groups.items():
            s = 0.0
            for t in ts:
                z, a, r, zn, term = data[t]
                target = r
                if not term:
                    c = succ[t]
                    if c not in vcache:
                        vcache[c] = value(c, theta)
                    target += gamma * vcache[c]
                s += target
            new[p] = s / len(ts)
        res = max(abs(new[p] - theta[p]) for p in new)
        for p, v in new.items():
            theta[p] = v
        if res <= tol or it >= max_it:
            break
    for p in range(P):
        if not hit[p]:
            theta[p] = theta[src[p]]
    return theta, it, src


def grid_values(grid, theta, src, points):
    A = grid.A
    out = []
    for z in points:
        c = grid.cell(z)
        q = [theta[src[c * A + a]] for a in range(A)]
        best = max(range(A), key=lambda a: (q[a], -a))
        out.append((q[best], best))
    return out


def grid_transfer(data_new, grid_new, theta_old, grid_old, src_old, data_old, gamma):
    A = grid_new.A
    groups = {}
    for t, (z, a, r, zn, term) in enumerate(data_new):
        groups.setdefault(grid_new.cell(z) * A + a, []).append(t)
    P = grid_new.ncells * A
    hit = [p in groups for p in range(P)]
    src = grid_new.sources(hit)
    theta = [0.0] * P
    for p, ts in groups.items():
        s = 0.0
        for t in ts:
            z, a, r, zn, term = data_old[t]
            target = r
            if not term:
                c = grid_old.cell(zn)
                target += gamma * max(theta_old[src_old[c * A + b]] for b in range(A))
            s += target
        theta[p] = s / len(ts)
    for p in range(P):
        if not hit[p]:
            theta[p] = theta[src[p]]
    return theta


def bounds(data):
    d = len(data[0][0])
    lo, hi = [], []
    for i in range(d):
        vals = [z[i] for (z, a, r, zn, term) in data] + [zn[i] for (z, a, r, zn, term) in data]
        lo.append(min(vals))
        hi.append(max(vals))
    return lo, hi


def kernel_weights(support, z, a, b, cutoff, kmax):
    r2 = (b * cutoff) ** 2
    cand = []
    for t, (zs, at) in enumerate(support):
        if at != a:
            continue
        d2 = 0.0
        for i in range(len(z)):
            d = zs[i] - z[i]
            d2 += d * d
        cand.append((d2, t))
    cand.sort()
    inside = [c for c in cand if c[0] <= r2][:kmax]
    if not inside:
        return [(cand[0][1], 1.0)]
    inv = 1.0 / (2.0 * b * b)
    w = [math.exp(-(d2 - inside[0][0]) * inv) for d2, t in inside]
    s = 0.0
    for x in w:
        s += x
    return [(t, x / s) for (d2, t), x in zip(inside, w)]


def kernel_fqi(data, b, cutoff, kmax, gamma, tol):
    support = [(z, a) for (z, a, r, zn, term) in data]
    rows = []
    for (z, a, r, zn, term) in data:
        rows.append(None if term else [kernel_weights(support, zn, ap, b, cutoff, kmax)
                                       for ap in range(4)])
    theta = [0.0] * len(data)
    it = 0
    while True:
        it += 1
        new = []
        for t, (z, a, r, zn, term) in enumerate(data):
            target = r
            if not term:
                best = None
                for ws in rows[t]:
                    s = 0.0
                    for idx, w in ws:
                        s += w * theta[idx]
                    best = s if best is None or s > best else best
                target += gamma * best
            new.append(target)
        res = max(abs(x - y) for x, y in zip(new, theta))
        theta = new
        if res <= tol:
            break
    return support, theta, it


def kernel_values(support, theta, b, cutoff, kmax, points):
    out = []
    for z in points:
        q = []
        for a in range(4):
            s = 0.0
            for idx, w in kernel_weights(support, z, a, b, cutoff, kmax):
                s += w * theta[idx]
            q.append(s)
        best = max(range(4), key=lambda a: (q[a], -a))
        out.append((q[best], best))
    return out


def main():
    pts = starts()
    d1 = dataset(identity)
    assert len(d1) == 1080
    g6 = Grid([6, 6], [0.0, 0.0], [6.0, 6.0])
    print("# D1 has %d transitions" % len(d1))

    for gamma, tol in ((1.0, 1e-9), (0.95, 1e-6)):
        theta, it, src = grid_fqi(d1, g6, gamma, tol)
        vals = grid_values(g6, theta, src, [identity(x, y) for x, y in pts])
        print("grid6 gamma=%r tol=%r iterations %d" % (gamma, tol, it))
        print("grid6 gamma=%r values %s" % (gamma, ", ".join(repr(v) for v, a in vals)))

    # Kernel averager on D1.
    for b, cutoff, kmax in ((0.3, 3.0, 16),):
        support, theta, it = kernel_fqi(d1, b, cutoff, kmax, 0.95, 1e-6)
        vals = kernel_values(support, theta, b, cutoff, kmax, [identity(x, y) for x, y in pts])
        print("kernel b=%r cutoff=%r k=%d iterations %d" % (b, cutoff, kmax, it))
        print("kernel values %s" % ", ".join(repr(v) for v, a in vals))
        print("kernel actions %s" % ", ".join(str(a) for v, a in vals))

    # Transfer from (x, y) on the 6x6 grid into the warped space on a g x g grid.
    theta_old, it_old, src_old = grid_fqi(d1, g6, 0.95, 1e-6)
    dw = dataset(warp)
    lo, hi = bounds(dw)
    print("warp bounds lo %r %r hi %r %r" % (lo[0], lo[1], hi[0], hi[1]))
    for g in (8, 12):
        gw = Grid([g, g], lo, hi)
        theta_zero, it_zero, src_w = grid_fqi(dw, gw, 0.95, 1e-6)
        init = grid_transfer(dw, gw, theta_old, g6, src_old, d1, 0.95)
        theta_tr, it_tr, _ = grid_fqi(dw, gw, 0.95, 1e-6, init=init)
        vz = grid_values(gw, theta_zero, src_w, [warp(x, y) for x, y in pts])
        vt = grid_values(gw, theta_tr, src_w, [warp(x, y) for x, y in pts])
        print("transfer grid %d: iterations from zero %d, from transfer %d" % (g, it_zero, it_tr))
        print("transfer grid %d values from zero %s" % (g, ", ".join(repr(v) for v, a in vz)))
        print("transfer grid %d actions %s" % (g, ", ".join(str(a) for v, a in vz)))
        print("transfer grid %d max |zero - transfer| %r" %
              (g, max(abs(a[0] - b[0]) for a, b in zip(vz, vt))))


if __name__ == "__main__":
    main()
