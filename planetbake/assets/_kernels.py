"""Numba kernels behind the assets and their placement; imported on first use.

Each replaces a numpy formulation that made many calls on small arrays or
dense temporaries, and gives exactly its results (the numpy formulations stay
in tests/test_asset_kernels.py as the reference; the C twins in
_native/kernels.c are compared with these bit for bit in tests/test_native.py):

- ``nearest_faces`` (lod.py's colour search): a grid of the centroids finds
  the triangles lod's bounding-sphere test keeps (widened by a relative
  1e-12 against rounding of the squared form: a triangle it drops lies more
  than 1e-9 farther than a kept one) and measures them with
  lod.closest_on_triangles's operations, the least distance then the lower
  index winning.
- ``throw_darts`` and ``admit_darts`` (placement.poisson_sphere): each
  point's darts built from numpy's angles in numpy's order, tested against
  the grid until one is free; a batch admitted with numpy's grid writes.
- ``locate_faces`` (placement's surface hits): geometry.icosphere.locate's
  descent, row by row.
- ``flat_soup`` (_common.soup_from_triangles): float32 rounding, the
  degenerate test and unit face normals.

Three-term dot products are summed x, z, y: the order numpy's
einsum("ij,ij->i") sums contiguous rows in on x86-64 (see geometry/_kernels.py).
Compiled without fastmath, bounds checked (a bad index raises IndexError).
"""

from __future__ import annotations

import numpy as np

from .._jit import jit

_OPTIONS = {"fastmath": False, "error_model": "numpy", "boundscheck": True, "nogil": True}
_WIDEN = 1.0 + 1e-12  # the squared pruning bound, widened against rounding


_INLINE = dict(_OPTIONS, inline="always")


@jit(**_INLINE)
def _dot(ax, ay, az, bx, by, bz):
    """A dot product summed x, z, y: numpy's einsum("ij,ij->i") on contiguous rows."""
    return ax * bx + az * bz + ay * by


@jit(**_INLINE)
def _triangle_distance(px, py, pz, tri, t):
    """lod.closest_on_triangles for point p and triangle tri[t] (3, 3): the same
    operations in the same order (Ericson's regions, np.select's first true
    branch), and its fallback: a distance that is not finite becomes the least
    of the corner distances (summed x, y, z as np.linalg.norm, NaN if one is)."""
    ax, ay, az = tri[t, 0, 0], tri[t, 0, 1], tri[t, 0, 2]
    bx, by, bz = tri[t, 1, 0], tri[t, 1, 1], tri[t, 1, 2]
    cx, cy, cz = tri[t, 2, 0], tri[t, 2, 1], tri[t, 2, 2]
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = _dot(abx, aby, abz, apx, apy, apz)
    d2 = _dot(acx, acy, acz, apx, apy, apz)
    bpx, bpy, bpz = px - bx, py - by, pz - bz
    d3 = _dot(abx, aby, abz, bpx, bpy, bpz)
    d4 = _dot(acx, acy, acz, bpx, bpy, bpz)
    cpx, cpy, cpz = px - cx, py - cy, pz - cz
    d5 = _dot(abx, aby, abz, cpx, cpy, cpz)
    d6 = _dot(acx, acy, acz, cpx, cpy, cpz)
    vc = d1 * d4 - d3 * d2
    vb = d5 * d2 - d1 * d6
    va = d3 * d6 - d5 * d4
    if d1 <= 0 and d2 <= 0:
        qx, qy, qz = ax, ay, az
    elif d3 >= 0 and d4 <= d3:
        qx, qy, qz = bx, by, bz
    elif vc <= 0 and d1 >= 0 and d3 <= 0:
        v = d1 / (d1 - d3)
        qx, qy, qz = ax + abx * v, ay + aby * v, az + abz * v
    elif d6 >= 0 and d5 <= d6:
        qx, qy, qz = cx, cy, cz
    elif vb <= 0 and d2 >= 0 and d6 <= 0:
        w = d2 / (d2 - d6)
        qx, qy, qz = ax + acx * w, ay + acy * w, az + acz * w
    elif va <= 0 and d4 - d3 >= 0 and d5 - d6 >= 0:
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        qx, qy, qz = bx + (cx - bx) * w, by + (cy - by) * w, bz + (cz - bz) * w
    else:
        denom = 1.0 / (va + vb + vc)
        v = vb * denom
        w = vc * denom
        qx = ax + abx * v + acx * w
        qy = ay + aby * v + acy * w
        qz = az + abz * v + acz * w
    dx, dy, dz = px - qx, py - qy, pz - qz
    d = np.sqrt(_dot(dx, dy, dz, dx, dy, dz))
    if np.isfinite(d):
        return d
    best = np.inf
    for k in range(3):
        ex, ey, ez = tri[t, k, 0] - px, tri[t, k, 1] - py, tri[t, k, 2] - pz
        e = np.sqrt(ex * ex + ey * ey + ez * ez)
        if np.isnan(e):
            return e
        if e < best:
            best = e
    return best


@jit(**_INLINE)
def _cell_span(x, rad, lo, size, dim):
    """The cells (first, last) of one grid axis that [x - rad, x + rad] meets, clamped."""
    a = np.floor((x - rad - lo) / size)
    b = np.floor((x + rad - lo) / size)
    i0 = 0
    i1 = dim - 1
    if a > 0:
        i0 = int(min(a, dim - 1.0))
    if b < dim - 1:
        i1 = int(max(b, 0.0))
    return i0, i1


@jit(**_OPTIONS)
def nearest_faces(points, tri, centroid, reach, lo, size, dims, start, order, slack, face, dist):
    """face[i], dist[i]: the triangle of tri (m, 3, 3) nearest points[i] (n, 3) and its
    distance (lod.closest_on_triangles), least distance first, then lower index.

    Only the triangles lod's bounding-sphere test keeps for the point (|p - c_t| -
    reach[t] <= the least |p - c| + slack) are measured, found
    through a grid of the centroids (m, 3): cells of ``size`` from corner ``lo``
    (3,), ``dims`` (3,) int64 cells per axis, the triangles of cell c being
    order[start[c]:start[c + 1]]. reach (m,): each triangle's farthest corner
    from its centroid. A point with no candidate (NaN input) gets face -1.
    """
    if not size > 0:
        raise ValueError("nearest faces: the grid's cell size must be positive")
    n = points.shape[0]
    g0, g1, g2 = dims[0], dims[1], dims[2]
    rmax = 0.0
    for t in range(reach.shape[0]):
        if reach[t] > rmax:
            rmax = reach[t]
    for i in range(n):
        px, py, pz = points[i, 0], points[i, 1], points[i, 2]
        # The nearest centroid: boxes of growing half-width until one holds it.
        best = np.inf
        rad = size
        while True:
            box = rad * (1.0 + 1e-6) + size * 1e-6
            x0, x1 = _cell_span(px, box, lo[0], size, g0)
            y0, y1 = _cell_span(py, box, lo[1], size, g1)
            z0, z1 = _cell_span(pz, box, lo[2], size, g2)
            for cx in range(x0, x1 + 1):
                for cy in range(y0, y1 + 1):
                    for cz in range(z0, z1 + 1):
                        c = (cx * g1 + cy) * g2 + cz
                        for s in range(start[c], start[c + 1]):
                            t = order[s]
                            dx = px - centroid[t, 0]
                            dy = py - centroid[t, 1]
                            dz = pz - centroid[t, 2]
                            d2 = dx * dx + dy * dy + dz * dz
                            if d2 < best:
                                best = d2
            whole = x0 == 0 and y0 == 0 and z0 == 0
            whole = whole and x1 == g0 - 1 and y1 == g1 - 1 and z1 == g2 - 1
            if best <= rad * rad or whole:
                break
            rad *= 2.0
        bound = np.sqrt(best) + slack
        # The bounding-sphere test on every centroid within bound + max reach.
        box = (bound + rmax) * (1.0 + 1e-6) + size * 1e-6
        x0, x1 = _cell_span(px, box, lo[0], size, g0)
        y0, y1 = _cell_span(py, box, lo[1], size, g1)
        z0, z1 = _cell_span(pz, box, lo[2], size, g2)
        won = -1
        wd = np.nan
        for cx in range(x0, x1 + 1):
            for cy in range(y0, y1 + 1):
                for cz in range(z0, z1 + 1):
                    c = (cx * g1 + cy) * g2 + cz
                    for s in range(start[c], start[c + 1]):
                        t = order[s]
                        dx = px - centroid[t, 0]
                        dy = py - centroid[t, 1]
                        dz = pz - centroid[t, 2]
                        lim = bound + reach[t]
                        if dx * dx + dy * dy + dz * dz <= lim * lim * _WIDEN:
                            d = _triangle_distance(px, py, pz, tri, t)
                            # lexsort's order: distance (NaN last), then index.
                            if won < 0 or d < wd or (d == wd and t < won):
                                won, wd = t, d
                            elif np.isnan(wd) and (not np.isnan(d) or t < won):
                                won, wd = t, d
        face[i] = won
        dist[i] = wd


@jit(**_INLINE)
def _dart_key(x, y, z, cell, pad, dim):
    """placement.poisson_sphere's grid cell of a unit point: floor((p + 1) / cell) + pad."""
    c0 = np.int64(np.floor((x + 1.0) / cell)) + pad
    c1 = np.int64(np.floor((y + 1.0) / cell)) + pad
    c2 = np.int64(np.floor((z + 1.0) / cell)) + pad
    return (c0 * dim + c1) * dim + c2


@jit(**_OPTIONS)
def throw_darts(p, psi, theta, grid, offsets, pts, r2, cell, pad, dim, chosen, picks):
    """One round of placement.poisson_sphere's darts, lazily: for each active
    point p[i] (t, 3) the darts j < k in order, q = unit(cos(theta[i, j]) p[i]
    + sin(theta[i, j]) (cos(psi[i, j]) e1 + sin(psi[i, j]) e2)) with e1 =
    branching.perpendicular(p[i]) and e2 = p[i] x e1 (numpy's operations and
    order; cos and sin are the C library's, which numpy's float64 cos and sin
    are), until one is free (free_darts's test); chosen[i] = that j (or -1),
    picks[i] = that dart.
    """
    for i in range(p.shape[0]):
        chosen[i] = -1
        px, py, pz = p[i, 0], p[i, 1], p[i, 2]
        hx, hy, hz = (1.0, 0.0, 0.0) if np.abs(px) < 0.9 else (0.0, 0.0, 1.0)
        ux, uy, uz = hy * pz - hz * py, hz * px - hx * pz, hx * py - hy * px
        length = np.sqrt(ux * ux + uz * uz + uy * uy)
        if length == 0.0:
            length = 1.0
        ax, ay, az = ux / length, uy / length, uz / length  # e1
        bx, by, bz = py * az - pz * ay, pz * ax - px * az, px * ay - py * ax  # e2
        for j in range(psi.shape[1]):
            cp, sp = np.cos(psi[i, j]), np.sin(psi[i, j])
            ct, st = np.cos(theta[i, j]), np.sin(theta[i, j])
            qx = ct * px + st * (cp * ax + sp * bx)
            qy = ct * py + st * (cp * ay + sp * by)
            qz = ct * pz + st * (cp * az + sp * bz)
            length = np.sqrt(qx * qx + qz * qz + qy * qy)
            if length == 0.0:
                length = 1.0
            qx, qy, qz = qx / length, qy / length, qz / length
            key = _dart_key(qx, qy, qz, cell, pad, dim)
            good = True
            for o in range(offsets.shape[0]):
                g = grid[key + offsets[o]]
                if g >= 0:
                    dx = pts[g, 0] - qx
                    dy = pts[g, 1] - qy
                    dz = pts[g, 2] - qz
                    if dx * dx + dz * dz + dy * dy < r2:
                        good = False
                        break
            if good:
                chosen[i] = j
                picks[i, 0], picks[i, 1], picks[i, 2] = qx, qy, qz
                break


@jit(**_OPTIONS)
def admit_darts(q, grid, offsets, pts, count, r2, cell, pad, dim, keys, new):
    """placement.poisson_sphere's admit: add the free darts q (m, 3) to pts from row
    ``count`` and to the grid; returns how many were added (their rows count..).

    Of darts sharing a cell the first is a candidate; a candidate is dropped
    if an earlier candidate lies within r (squared distance summed x, z, y,
    compared with <), dropped or not. keys (m,) int64 and new (m,) bool are
    scratch. Every grid write is numpy's, in its order: candidates entered as
    -2 - i, then cleared to -1, then the survivors' rows.
    """
    m = q.shape[0]
    for i in range(m):
        keys[i] = _dart_key(q[i, 0], q[i, 1], q[i, 2], cell, pad, dim)
        new[i] = grid[keys[i]] > -2
        if new[i]:
            grid[keys[i]] = -2 - i
    for i in range(m):
        if new[i]:
            for o in range(offsets.shape[0]):
                code = grid[keys[i] + offsets[o]]
                if code <= -2 and -2 - code < i:
                    j = -2 - code
                    dx = q[j, 0] - q[i, 0]
                    dy = q[j, 1] - q[i, 1]
                    dz = q[j, 2] - q[i, 2]
                    if dx * dx + dz * dz + dy * dy < r2:
                        new[i] = False  # lost: stays entered until all are checked
                        break
    for i in range(m):
        if grid[keys[i]] <= -2:
            grid[keys[i]] = -1
    added = 0
    for i in range(m):
        if new[i]:
            row = count + added
            pts[row, 0], pts[row, 1], pts[row, 2] = q[i, 0], q[i, 1], q[i, 2]
            grid[keys[i]] = row
            added += 1
    return added


@jit(**_INLINE)
def _unit_sum(ax, ay, az, bx, by, bz):
    """geometry.icosphere._unit_sum of one row: (a + b) / |a + b|, summed x, z, y."""
    x, y, z = ax + bx, ay + by, az + bz
    length = np.sqrt(x * x + z * z + y * y)
    return x / length, y / length, z / length


@jit(**_INLINE)
def _side(dx, dy, dz, px, py, pz, qx, qy, qz):
    """geometry.icosphere._side of one row: d . (p x q), np.cross's products, einsum's sum."""
    return _dot(dx, dy, dz, py * qz - pz * qy, pz * qx - px * qz, px * qy - py * qx)


@jit(**_OPTIONS)
def locate_faces(d, edges, corners, level, face):
    """geometry.icosphere.locate: face[i] (n,) int64, the face of the level-``level``
    icosphere that direction d[i] (n, 3) points into, by locate's arithmetic.

    edges (20, 3, 3): np.cross of each icosahedron face's corners (20, 3, 3)
    with the next corner (a x b, b x c, c x a). Level 0: the face whose least
    edge-plane product is largest (einsum's sums, min's and argmax's NaN and
    tie rules). Each level then splits the face at its unit edge midpoints
    and keeps the child whose edge planes d is inside of, as numpy's argmax
    picks it (first of the largest, a NaN first), the middle child when no
    side is positive.
    """
    for i in range(d.shape[0]):
        x, y, z = d[i, 0], d[i, 1], d[i, 2]
        f = 0
        top = 0.0
        for g in range(edges.shape[0]):
            low = _dot(x, y, z, edges[g, 0, 0], edges[g, 0, 1], edges[g, 0, 2])
            for k in range(1, 3):
                v = _dot(x, y, z, edges[g, k, 0], edges[g, k, 1], edges[g, k, 2])
                if not np.isnan(low) and (np.isnan(v) or v < low):
                    low = v
            if g == 0 or (not np.isnan(top) and (np.isnan(low) or low > top)):
                f, top = g, low
        ax, ay, az = corners[f, 0, 0], corners[f, 0, 1], corners[f, 0, 2]
        bx, by, bz = corners[f, 1, 0], corners[f, 1, 1], corners[f, 1, 2]
        cx, cy, cz = corners[f, 2, 0], corners[f, 2, 1], corners[f, 2, 2]
        for _ in range(level):
            abx, aby, abz = _unit_sum(ax, ay, az, bx, by, bz)
            bcx, bcy, bcz = _unit_sum(bx, by, bz, cx, cy, cz)
            cax, cay, caz = _unit_sum(cx, cy, cz, ax, ay, az)
            s0 = _side(x, y, z, abx, aby, abz, cax, cay, caz)
            s1 = _side(x, y, z, bcx, bcy, bcz, abx, aby, abz)
            s2 = _side(x, y, z, cax, cay, caz, bcx, bcy, bcz)
            k, best = 0, s0
            if not np.isnan(best):
                if np.isnan(s1) or s1 > best:
                    k, best = 1, s1
            if not np.isnan(best):
                if np.isnan(s2) or s2 > best:
                    k, best = 2, s2
            if not best > 0:
                k = 3
            f = 4 * f + k
            if k == 0:
                bx, by, bz, cx, cy, cz = abx, aby, abz, cax, cay, caz
            elif k == 1:
                ax, ay, az, bx, by, bz, cx, cy, cz = bx, by, bz, bcx, bcy, bcz, abx, aby, abz
            elif k == 2:
                ax, ay, az, bx, by, bz, cx, cy, cz = cx, cy, cz, cax, cay, caz, bcx, bcy, bcz
            else:
                ax, ay, az, bx, by, bz, cx, cy, cz = abx, aby, abz, bcx, bcy, bcz, cax, cay, caz
        face[i] = f


@jit(**_OPTIONS)
def flat_soup(tri, area, keep, positions, normals):
    """_common.soup_from_triangles's geometry: how many triangles of tri (m, 3, 3)
    float64 it keeps (keep (m,) bool), their float32 corners in positions
    (3 m, 3) float32 and their unit face normals per corner in normals (3 m, 3)
    float32, the kept ones first.

    A triangle is kept when its float32-rounded corners are finite and its
    doubled area exceeds ``area`` (_common.DEGENERATE_AREA) times the squared
    diagonal of the finite corners' box (_common.nondegenerate's test and sums).
    """
    m = tri.shape[0]
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    anyfinite = False
    for i in range(m):
        finite = True
        for k in range(3):
            for j in range(3):
                if not np.isfinite(np.float64(np.float32(tri[i, k, j]))):
                    finite = False
        keep[i] = finite
        if finite:
            anyfinite = True
            for k in range(3):
                for j in range(3):
                    v = np.float64(np.float32(tri[i, k, j]))
                    if v < lo[j]:
                        lo[j] = v
                    if v > hi[j]:
                        hi[j] = v
    if not anyfinite:
        return 0
    dx, dy, dz = hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]
    diag2 = dx * dx + dy * dy + dz * dz
    limit = area * (1e-30 if 1e-30 > diag2 else diag2)
    count = 0
    for i in range(m):
        if not keep[i]:
            continue
        ax = np.float64(np.float32(tri[i, 0, 0]))
        ay = np.float64(np.float32(tri[i, 0, 1]))
        az = np.float64(np.float32(tri[i, 0, 2]))
        bx = np.float64(np.float32(tri[i, 1, 0]))
        by = np.float64(np.float32(tri[i, 1, 1]))
        bz = np.float64(np.float32(tri[i, 1, 2]))
        cx = np.float64(np.float32(tri[i, 2, 0]))
        cy = np.float64(np.float32(tri[i, 2, 1]))
        cz = np.float64(np.float32(tri[i, 2, 2]))
        ux, uy, uz = bx - ax, by - ay, bz - az
        wx, wy, wz = cx - ax, cy - ay, cz - az
        nx, ny, nz = uy * wz - uz * wy, uz * wx - ux * wz, ux * wy - uy * wx
        area2 = np.sqrt(_dot(nx, ny, nz, nx, ny, nz))
        if not area2 > limit:
            keep[i] = False
            continue
        nx, ny, nz = nx / area2, ny / area2, nz / area2
        for k in range(3):
            row = 3 * count + k
            for j in range(3):
                positions[row, j] = np.float32(tri[i, k, j])
            normals[row, 0] = np.float32(nx)
            normals[row, 1] = np.float32(ny)
            normals[row, 2] = np.float32(nz)
        count += 1
    return count
