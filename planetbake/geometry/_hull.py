"""Numba kernels behind ``geometry.collider``: an incremental 3D convex hull
(quickhull's farthest-point order) and brute-force point-to-triangle distances.

Compiled (and cached on disk) when this module is imported: ``geometry.collider``
reaches it through ``_native.kernels("hull")`` inside the functions that need it,
and only on the numba backend (the C twins in ``_native/kernels.c`` otherwise), so
neither ``planetbake --help`` nor a native bake loads numba. These stay the
reference the C kernels are compared with, bit for bit (tests/test_native.py).
Every loop here runs in machine code; the callers pass whole arrays.
"""

from __future__ import annotations

import numpy as np

from .._jit import jit

_OPTIONS = {"fastmath": False, "error_model": "numpy", "boundscheck": True}
_INLINE = dict(_OPTIONS, inline="always")


@jit(**_INLINE)
def _plane(p, a, b, c):
    """Unit normal and offset of the plane through p[a], p[b], p[c] (counter-clockwise)."""
    ux, uy, uz = p[b, 0] - p[a, 0], p[b, 1] - p[a, 1], p[b, 2] - p[a, 2]
    wx, wy, wz = p[c, 0] - p[a, 0], p[c, 1] - p[a, 1], p[c, 2] - p[a, 2]
    nx, ny, nz = uy * wz - uz * wy, uz * wx - ux * wz, ux * wy - uy * wx
    length = np.sqrt(nx * nx + ny * ny + nz * nz)
    if length == 0.0:
        length = 1.0
    nx, ny, nz = nx / length, ny / length, nz / length
    return nx, ny, nz, nx * p[a, 0] + ny * p[a, 1] + nz * p[a, 2]


@jit(**_OPTIONS)
def hull_faces(p, eps, capacity):
    """Faces (k, 3) int64 into ``p`` (n, 3) float64 of its convex hull, outward and
    counter-clockwise; an empty array when the points span no volume (or the face
    capacity ran out: the caller retries with more).

    Quickhull's order: the point farthest outside the current hull is added next,
    the faces it sees (or lies on) removed and its horizon coned to it; a point
    within ``eps`` of the hull counts as inside.
    """
    n = p.shape[0]
    empty = np.zeros((0, 3), np.int64)
    if n < 4:
        return empty
    # The first tetrahedron: the extremes in x, the point farthest from their
    # line, the point farthest from their plane.
    i0 = 0
    for i in range(n):
        if p[i, 0] < p[i0, 0]:
            i0 = i
    i1, best = i0, -1.0
    for i in range(n):
        d = (p[i, 0] - p[i0, 0]) ** 2 + (p[i, 1] - p[i0, 1]) ** 2 + (p[i, 2] - p[i0, 2]) ** 2
        if d > best:
            i1, best = i, d
    if best <= eps * eps:
        return empty
    ex, ey, ez = p[i1, 0] - p[i0, 0], p[i1, 1] - p[i0, 1], p[i1, 2] - p[i0, 2]
    i2, best = i0, -1.0
    for i in range(n):
        vx, vy, vz = p[i, 0] - p[i0, 0], p[i, 1] - p[i0, 1], p[i, 2] - p[i0, 2]
        cx, cy, cz = vy * ez - vz * ey, vz * ex - vx * ez, vx * ey - vy * ex
        d = cx * cx + cy * cy + cz * cz
        if d > best:
            i2, best = i, d
    if best <= (eps * eps) * (ex * ex + ey * ey + ez * ez):
        return empty
    nx, ny, nz, off = _plane(p, i0, i1, i2)
    i3, best = i0, -1.0
    for i in range(n):
        d = abs(nx * p[i, 0] + ny * p[i, 1] + nz * p[i, 2] - off)
        if d > best:
            i3, best = i, d
    if best <= eps:
        return empty

    faces = np.zeros((capacity, 3), np.int64)
    planes = np.zeros((capacity, 4), np.float64)
    alive = np.zeros(capacity, np.bool_)
    count = 0
    if nx * p[i3, 0] + ny * p[i3, 1] + nz * p[i3, 2] - off > 0:
        i1, i2 = i2, i1  # i3 must lie behind face (i0, i1, i2)
    for a, b, c in ((i0, i1, i2), (i0, i3, i1), (i1, i3, i2), (i2, i3, i0)):
        faces[count, 0], faces[count, 1], faces[count, 2] = a, b, c
        planes[count, 0], planes[count, 1], planes[count, 2], planes[count, 3] = _plane(p, a, b, c)
        alive[count] = True
        count += 1

    # owner[i]: a face point i lies outside of, -1 once it is inside or a hull vertex.
    owner = np.full(n, -1, np.int64)
    dist = np.zeros(n, np.float64)
    for i in range(n):
        for f in range(count):
            d = planes[f, 0] * p[i, 0] + planes[f, 1] * p[i, 1] + planes[f, 2] * p[i, 2]
            d -= planes[f, 3]
            if d > eps and d > dist[i]:
                owner[i], dist[i] = f, d
    for i in (i0, i1, i2, i3):
        owner[i] = -1

    visible = np.zeros(capacity, np.int64)
    horizon = np.zeros((capacity, 2), np.int64)
    while True:
        far, best = -1, 0.0
        for i in range(n):
            if owner[i] >= 0 and dist[i] > best:
                far, best = i, dist[i]
        if far < 0:
            break
        nvis = 0
        for f in range(count):
            if alive[f]:
                d = planes[f, 0] * p[far, 0] + planes[f, 1] * p[far, 1] + planes[f, 2] * p[far, 2]
                # Faces ``far`` lies on (within eps) go too: coning their edges to
                # it would make faces of no area, whose planes see nothing.
                if d - planes[f, 3] > -eps:
                    visible[nvis] = f
                    nvis += 1
        # Keep the seen faces edge-connected to the face that holds ``far``: where
        # rounding splits the faces ``far`` is (nearly) coplanar with, one region.
        seed = owner[far]
        cand = visible[:nvis].copy()
        reached = np.zeros(nvis, np.bool_)
        for j in range(nvis):
            if cand[j] == seed:
                reached[j] = True
                visible[0] = seed
        nvis_kept = 1
        head = 0
        while head < nvis_kept:
            f = visible[head]
            head += 1
            for j in range(nvis):
                if reached[j]:
                    continue
                g = cand[j]
                shared = False
                for k in range(3):
                    a, b = faces[f, k], faces[f, (k + 1) % 3]
                    for kk in range(3):
                        if faces[g, kk] == b and faces[g, (kk + 1) % 3] == a:
                            shared = True
                if shared:
                    reached[j] = True
                    visible[nvis_kept] = g
                    nvis_kept += 1
        nvis = nvis_kept
        # The horizon: edges of seen faces whose twin belongs to an unseen face.
        nh = 0
        for j in range(nvis):
            f = visible[j]
            for k in range(3):
                a, b = faces[f, k], faces[f, (k + 1) % 3]
                twin_seen = False
                for jj in range(nvis):
                    g = visible[jj]
                    for kk in range(3):
                        if faces[g, kk] == b and faces[g, (kk + 1) % 3] == a:
                            twin_seen = True
                if not twin_seen:
                    horizon[nh, 0], horizon[nh, 1] = a, b
                    nh += 1
        if count + nh > capacity:
            return empty
        for j in range(nvis):
            alive[visible[j]] = False
        for h in range(nh):
            a, b = horizon[h, 0], horizon[h, 1]
            faces[count, 0], faces[count, 1], faces[count, 2] = a, b, far
            planes[count, 0], planes[count, 1], planes[count, 2], planes[count, 3] = _plane(
                p, a, b, far
            )
            alive[count] = True
            count += 1
        owner[far] = -1
        # The points the removed faces held go to a face they are outside of, or in
        # (every live face is asked, not only the new ones: rounding may leave a
        # point outside an old face next to the new ones).
        for i in range(n):
            f = owner[i]
            if f >= 0 and not alive[f]:
                owner[i], dist[i] = -1, 0.0
                for g in range(count):
                    if not alive[g]:
                        continue
                    d = planes[g, 0] * p[i, 0] + planes[g, 1] * p[i, 1] + planes[g, 2] * p[i, 2]
                    d -= planes[g, 3]
                    if d > eps and d > dist[i]:
                        owner[i], dist[i] = g, d
    kept = 0
    for f in range(count):
        if alive[f]:
            kept += 1
    out = np.zeros((kept, 3), np.int64)
    j = 0
    for f in range(count):
        if alive[f]:
            out[j, 0], out[j, 1], out[j, 2] = faces[f, 0], faces[f, 1], faces[f, 2]
            j += 1
    return out


@jit(**_INLINE)
def _segment_point(px, py, pz, ax, ay, az, bx, by, bz):
    """Squared distance from point p to segment ab."""
    ux, uy, uz = bx - ax, by - ay, bz - az
    wx, wy, wz = px - ax, py - ay, pz - az
    uu = ux * ux + uy * uy + uz * uz
    t = 0.0 if uu == 0.0 else (wx * ux + wy * uy + wz * uz) / uu
    t = min(1.0, max(0.0, t))
    dx, dy, dz = wx - t * ux, wy - t * uy, wz - t * uz
    return dx * dx + dy * dy + dz * dz


@jit(**_INLINE)
def _triangle_d2(px, py, pz, tri, f):
    """Squared distance from point p to triangle ``tri[f]``: inside the triangle's
    prism the distance to its plane, else the distance to its nearest edge."""
    ax, ay, az = tri[f, 0, 0], tri[f, 0, 1], tri[f, 0, 2]
    bx, by, bz = tri[f, 1, 0], tri[f, 1, 1], tri[f, 1, 2]
    cx, cy, cz = tri[f, 2, 0], tri[f, 2, 1], tri[f, 2, 2]
    ux, uy, uz = bx - ax, by - ay, bz - az
    vx, vy, vz = cx - ax, cy - ay, cz - az
    nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
    nn = nx * nx + ny * ny + nz * nz
    wx, wy, wz = px - ax, py - ay, pz - az
    inside = False
    d2 = np.inf
    if nn > 0.0:
        # Barycentric sides: p projects inside when it is left of every edge.
        s0 = nx * (uy * wz - uz * wy) + ny * (uz * wx - ux * wz) + nz * (ux * wy - uy * wx)
        qx, qy, qz = px - bx, py - by, pz - bz
        ex, ey, ez = cx - bx, cy - by, cz - bz
        s1 = nx * (ey * qz - ez * qy) + ny * (ez * qx - ex * qz) + nz * (ex * qy - ey * qx)
        rx, ry, rz = px - cx, py - cy, pz - cz
        gx, gy, gz = ax - cx, ay - cy, az - cz
        s2 = nx * (gy * rz - gz * ry) + ny * (gz * rx - gx * rz) + nz * (gx * ry - gy * rx)
        if s0 >= 0.0 and s1 >= 0.0 and s2 >= 0.0:
            inside = True
            h = nx * wx + ny * wy + nz * wz
            d2 = h * h / nn
    if not inside:
        d2 = min(
            _segment_point(px, py, pz, ax, ay, az, bx, by, bz),
            _segment_point(px, py, pz, bx, by, bz, cx, cy, cz),
            _segment_point(px, py, pz, cx, cy, cz, ax, ay, az),
        )
    return d2


# Triangles per group of the nearest-triangle search: a group's sphere (holding
# its triangles' spheres) skips all of them at once.
GROUP = 16


@jit(**_OPTIONS)
def nearest_distances(points, tri):
    """(n,) float64 distance from each of ``points`` (n, 3) to the nearest of the
    triangles ``tri`` (m, 3, 3).

    Each triangle has a bounding sphere (centroid, farthest corner), each run of
    ``GROUP`` triangles one around theirs; a group, then a triangle, is skipped
    when its sphere cannot hold a point nearer than the best so far. The best
    starts at the triangle whose sphere is nearest within the group whose sphere
    is nearest. Skipping only what cannot be nearer, the answer is the distance
    to the nearest triangle whichever order the triangles are tried in.
    """
    n, m = points.shape[0], tri.shape[0]
    out = np.empty(n, np.float64)
    if n > 0 and m == 0:
        raise IndexError("nearest_distances: no triangles")
    centre = np.empty((m, 3), np.float64)
    reach = np.empty(m, np.float64)
    for f in range(m):
        for j in range(3):
            centre[f, j] = (tri[f, 0, j] + tri[f, 1, j] + tri[f, 2, j]) / 3.0
        r = 0.0
        for k in range(3):
            dx = tri[f, k, 0] - centre[f, 0]
            dy = tri[f, k, 1] - centre[f, 1]
            dz = tri[f, k, 2] - centre[f, 2]
            r = max(r, np.sqrt(dx * dx + dy * dy + dz * dz))
        reach[f] = r
    groups = (m + GROUP - 1) // GROUP
    gcentre = np.zeros((groups, 3), np.float64)
    greach = np.zeros(groups, np.float64)
    for g in range(groups):
        lo, hi = g * GROUP, min(m, (g + 1) * GROUP)
        for j in range(3):
            acc = 0.0
            for f in range(lo, hi):
                acc += centre[f, j]
            gcentre[g, j] = acc / (hi - lo)
        r = 0.0
        for f in range(lo, hi):
            dx = centre[f, 0] - gcentre[g, 0]
            dy = centre[f, 1] - gcentre[g, 1]
            dz = centre[f, 2] - gcentre[g, 2]
            r = max(r, np.sqrt(dx * dx + dy * dy + dz * dz) + reach[f])
        greach[g] = r
    gbound = np.empty(groups, np.float64)
    for i in range(n):
        px, py, pz = points[i, 0], points[i, 1], points[i, 2]
        near, low = 0, np.inf
        for g in range(groups):
            dx, dy, dz = px - gcentre[g, 0], py - gcentre[g, 1], pz - gcentre[g, 2]
            gbound[g] = np.sqrt(dx * dx + dy * dy + dz * dz) - greach[g]
            if gbound[g] < low:
                near, low = g, gbound[g]
        first, low = near * GROUP, np.inf
        for f in range(near * GROUP, min(m, (near + 1) * GROUP)):
            dx, dy, dz = px - centre[f, 0], py - centre[f, 1], pz - centre[f, 2]
            bound = np.sqrt(dx * dx + dy * dy + dz * dz) - reach[f]
            if bound < low:
                first, low = f, bound
        best = _triangle_d2(px, py, pz, tri, first)
        for g in range(groups):
            if gbound[g] > 0.0 and gbound[g] * gbound[g] >= best:
                continue
            for f in range(g * GROUP, min(m, (g + 1) * GROUP)):
                dx, dy, dz = px - centre[f, 0], py - centre[f, 1], pz - centre[f, 2]
                bound = np.sqrt(dx * dx + dy * dy + dz * dz) - reach[f]
                if bound > 0.0 and bound * bound >= best:
                    continue
                d2 = _triangle_d2(px, py, pz, tri, f)
                if d2 < best:
                    best = d2
        out[i] = np.sqrt(best)
    return out


@jit(**_OPTIONS)
def radial_gap_max(unit, altitude, faces, group, normals, offsets):
    """The largest |r_render - r_proxy| along the rays from the centre through the
    render LOD0's samples: every vertex (``unit`` (V, 3) times ``altitude`` (V,),
    rounded to float32 as the files hold it) and every face centre (``faces`` (F, 3)).

    A sample on face f meets the planes of ``group[f]`` (``normals`` (G, W, 3),
    ``offsets`` (G, W)): a plane counts where it faces the ray and lies ahead of
    the centre (else its t is inf), and the proxy's radius along the ray is the
    least t. A vertex takes the last face that holds it; a vertex no face holds is
    not sampled. Scene units; NaN propagates as numpy's max.
    """
    nv, nf, width = unit.shape[0], faces.shape[0], offsets.shape[1]
    corners = np.empty((nv, 3), np.float64)
    owner = np.full(nv, -1, np.int64)
    for v in range(nv):
        for j in range(3):
            corners[v, j] = np.float64(np.float32(unit[v, j] * altitude[v]))
    for f in range(nf):
        for k in range(3):
            owner[faces[f, k]] = f
    best = -np.inf
    for s in range(nv + nf):
        if s < nv:
            if owner[s] < 0:
                continue
            px, py, pz = corners[s, 0], corners[s, 1], corners[s, 2]
            g = group[owner[s]]
        else:
            a, b, c = faces[s - nv, 0], faces[s - nv, 1], faces[s - nv, 2]
            px = (corners[a, 0] + corners[b, 0] + corners[c, 0]) / 3.0
            py = (corners[a, 1] + corners[b, 1] + corners[c, 1]) / 3.0
            pz = (corners[a, 2] + corners[b, 2] + corners[c, 2]) / 3.0
            g = group[s - nv]
        r = np.sqrt(px * px + py * py + pz * pz)
        dx, dy, dz = px / r, py / r, pz / r
        t = np.inf
        for w in range(width):
            h = offsets[g, w]
            facing = normals[g, w, 0] * dx + normals[g, w, 1] * dy + normals[g, w, 2] * dz
            tw = h / facing if facing > 0.0 and h > 0.0 else np.inf
            if tw < t:
                t = tw
        gap = abs(t - r)
        if gap != gap:
            best = gap
        elif best == best and gap > best:
            best = gap
    return best


@jit(**_OPTIONS)
def plane_gaps(points, slack, normals, offsets):
    """(n,) float64: |min over the planes f of (offsets[f] - normals[f] . points[i])|
    + slack[i], how far each point (n, 3) inside a convex hull lies from its
    boundary (planes: (m, 3) unit normals, (m,) offsets), plus its grid slack.
    The dot product summed x, y, z in order; NaN propagates as numpy's min."""
    n, m = points.shape[0], normals.shape[0]
    out = np.empty(n, np.float64)
    if n > 0 and m == 0:
        raise IndexError("plane_gaps: no planes")
    for i in range(n):
        px, py, pz = points[i, 0], points[i, 1], points[i, 2]
        low = np.inf
        for f in range(m):
            v = offsets[f] - (normals[f, 0] * px + normals[f, 1] * py + normals[f, 2] * pz)
            if v < low or v != v:
                low = v
        out[i] = abs(low) + slack[i]
    return out
