"""Simple reference formulations that planetbake's compiled kernels are held to.

Each kernel exists once, in C (planetbake/_native/src); the tests compare it with
a formulation a reader can check by eye: whole-array numpy in the kernel's order
of operations (then the bits must match), or brute force over every pair (then
the answer must, within rounding). Nothing here is tuned; nothing here runs in
a bake.
"""

from __future__ import annotations

import numpy as np


def row_lengths(v: np.ndarray) -> np.ndarray:
    """|v[i]| of rows (n, 3), the products summed x, z, y as every kernel sums them."""
    return np.sqrt(v[:, 0] * v[:, 0] + v[:, 2] * v[:, 2] + v[:, 1] * v[:, 1])


def normalize(v: np.ndarray) -> np.ndarray:
    """Rows (n, 3) over their lengths; zero rows stay zero."""
    length = row_lengths(v)
    length[length == 0] = 1.0
    return v / length[:, None]


def area_vectors(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    """(b - a) x (c - a) of faces f (m, 3) over v (n, 3): twice the area, along the normal."""
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return np.cross(b - a, c - a)


def vertex_normal_sums(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    """(3, n, 3): for each corner k, the area vectors of the faces whose corner k is
    each vertex, summed in face order from 0.0 (one bincount per corner and axis)."""
    w = area_vectors(v, f)
    out = np.zeros((3, len(v), 3))
    for k in range(3):
        for axis in range(3):
            out[k, :, axis] = np.bincount(f[:, k], w[:, axis], minlength=len(v))
    return out


def sorted_subdivide(v: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One icosphere subdivision by sorting: np.unique numbers the edge keys
    min * V + max, edge k gets midpoint V + k (planetbake 0.1.0's formulation)."""
    n_vertices = v.shape[0]
    ends = np.roll(f, -1, axis=1)
    keys = np.minimum(f, ends) * n_vertices + np.maximum(f, ends)
    unique_keys, inverse = np.unique(keys.reshape(-1), return_inverse=True)
    mids = inverse.reshape(-1, 3) + n_vertices
    lo, hi = np.divmod(unique_keys, n_vertices)
    vertices = np.concatenate([v, normalize(v[lo] + v[hi])])
    a, b, c = f[:, 0], f[:, 1], f[:, 2]
    ab, bc, ca = mids[:, 0], mids[:, 1], mids[:, 2]
    faces = np.stack(
        [
            np.stack([a, ab, ca], axis=1),
            np.stack([b, bc, ab], axis=1),
            np.stack([c, ca, bc], axis=1),
            np.stack([ab, bc, ca], axis=1),
        ],
        axis=1,
    ).reshape(-1, 3)
    return vertices, faces


def _segment(q: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    u = b - a
    uu = (u * u).sum(-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(uu == 0.0, 0.0, np.clip(((q - a) * u).sum(-1) / uu, 0, 1))
    d = q - (a + u * t[..., None])
    return np.sqrt((d * d).sum(-1))


def _closest(p: np.ndarray, tri: np.ndarray) -> np.ndarray:
    a, b, c = (tri[None, :, k] for k in range(3))
    q = p[:, None, :]
    n = np.cross(b - a, c - a)
    inside = np.ones(q.shape[:1] + a.shape[1:2], bool)
    for u, v in ((a, b), (b, c), (c, a)):
        inside &= (n * np.cross(v - u, q - u)).sum(-1) >= 0
    with np.errstate(invalid="ignore", divide="ignore"):
        plane = np.abs((n * (q - a)).sum(-1)) / np.sqrt((n * n).sum(-1))
        edges = np.minimum(np.minimum(_segment(q, a, b), _segment(q, b, c)), _segment(q, c, a))
    return np.where(inside & np.isfinite(plane), plane, edges).min(axis=1)


def nearest_distances(points: np.ndarray, tri: np.ndarray, step: int = 64) -> np.ndarray:
    """(n,) distance from each point (n, 3) to the nearest triangle (m, 3, 3), every
    point against every triangle: the plane's distance where the point projects
    inside the triangle, else the nearest of its three edges."""
    return np.concatenate(
        [_closest(points[s : s + step], tri) for s in range(0, len(points), step)] or [np.zeros(0)]
    )


def plane_gaps(
    points: np.ndarray, slack: np.ndarray, normals: np.ndarray, offsets: np.ndarray
) -> np.ndarray:
    """|min over planes of (offset - normal . point)| + slack, the dot product summed
    x, y, z in order; NaN propagates as numpy's min."""
    d = (
        normals[None, :, 0] * points[:, None, 0]
        + normals[None, :, 1] * points[:, None, 1]
        + normals[None, :, 2] * points[:, None, 2]
    )
    return np.abs((offsets[None, :] - d).min(axis=1)) + slack


def radial_gap_max(unit, altitude, faces, group, normals, offsets) -> float:  # type: ignore[no-untyped-def]
    """The planet proxy's largest radial gap as whole-array numpy: every LOD0 sample
    (float32 vertices, each on the last face that holds it, and face centres) and
    every plane of its group in (V + F, W) arrays."""
    corners = (unit * altitude[:, None]).astype(np.float32).astype(np.float64)
    owner = np.empty(len(corners), np.int64)
    owner[faces.reshape(-1)] = np.repeat(np.arange(len(faces), dtype=np.int64), 3)
    a, b, c = (corners[faces[:, k]] for k in range(3))
    samples = np.concatenate([corners, ((a + b) + c) / 3.0])
    on = group[np.concatenate([owner, np.arange(len(faces))])]
    x, y, z = samples[:, 0], samples[:, 1], samples[:, 2]
    r = np.sqrt((x * x + y * y) + z * z)
    d = samples / r[:, None]
    n = normals[on]
    facing = n[..., 0] * d[:, None, 0] + n[..., 1] * d[:, None, 1] + n[..., 2] * d[:, None, 2]
    with np.errstate(divide="ignore"):
        t = np.where((facing > 0) & (offsets[on] > 0), offsets[on] / facing, np.inf)
    return float(np.abs(t.min(axis=1) - r).max())


def adjacency(faces: np.ndarray, nv: int) -> tuple[np.ndarray, np.ndarray]:
    """CSR neighbour lists of a closed mesh: every half-edge a -> b of the faces (m, 3),
    sorted by (a, b); offsets (nv + 1,) from the counts."""
    a = np.concatenate([faces[:, 0], faces[:, 1], faces[:, 2]]).astype(np.int64)
    b = np.concatenate([faces[:, 1], faces[:, 2], faces[:, 0]]).astype(np.int64)
    order = np.lexsort((b, a))
    offsets = np.concatenate([[0], np.cumsum(np.bincount(a, minlength=nv))]).astype(np.int64)
    return offsets, b[order]


def graph_distances(  # type: ignore[no-untyped-def]
    offsets, neighbours, unit, source, wind=None, height=None, upwind=0.0, uphill=0.0
) -> np.ndarray:
    """Dijkstra with Python's heap on (distance, id) from every source vertex, an edge
    u -> v costing its chord c = |u - v| (products summed x, z, y), times 1 + upwind *
    max(0, -wind[u] . (v - u) / c), plus uphill * the rise of ``height`` when it rises.
    A path's cost is summed from its source in path order, whatever the queue's order,
    so the distances are the kernel's bits."""
    import heapq

    nv = len(offsets) - 1
    p = [tuple(float(c) for c in row) for row in unit]
    dist = [0.0 if source[v] else float("inf") for v in range(nv)]
    heap = [(0.0, v) for v in range(nv) if source[v]]
    heapq.heapify(heap)
    done = [False] * nv
    while heap:
        d, u = heapq.heappop(heap)
        if done[u] or d > dist[u]:
            continue
        done[u] = True
        for k in range(offsets[u], offsets[u + 1]):
            v = int(neighbours[k])
            if done[v]:
                continue
            dx, dy, dz = p[u][0] - p[v][0], p[u][1] - p[v][1], p[u][2] - p[v][2]
            c = float(np.sqrt(dx * dx + dz * dz + dy * dy))
            cost = c
            if wind is not None and upwind != 0.0 and c > 0.0:
                w = wind[u]
                ex, ey, ez = p[v][0] - p[u][0], p[v][1] - p[u][1], p[v][2] - p[u][2]
                along = (float(w[0]) * ex + float(w[2]) * ez + float(w[1]) * ey) / c
                cost = c * (1.0 + upwind * max(0.0, -along))
            if height is not None and uphill != 0.0:
                rise = float(height[v]) - float(height[u])
                if rise > 0.0:
                    cost = cost + uphill * rise
            if dist[u] + cost < dist[v]:
                dist[v] = dist[u] + cost
                heapq.heappush(heap, (dist[v], v))
    return np.array(dist)


def edge_lengths(offsets: np.ndarray, neighbours: np.ndarray, unit: np.ndarray) -> np.ndarray:
    """The unit chord of every CSR edge v -> neighbours[k], products summed x, z, y."""
    v = np.repeat(np.arange(len(offsets) - 1), np.diff(offsets))
    d = unit[v] - unit[neighbours]
    return np.sqrt(d[:, 0] * d[:, 0] + d[:, 2] * d[:, 2] + d[:, 1] * d[:, 1])


def vertex_areas(unit: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """A third of each face's area |(b - a) x (c - a)| / 2 added to its corners, face by
    face in order (ufunc.at adds in the order of its indices)."""
    a, b, c = (unit[faces[:, k]] for k in range(3))
    e1, e2 = b - a, c - a
    nx = e1[:, 1] * e2[:, 2] - e1[:, 2] * e2[:, 1]
    ny = e1[:, 2] * e2[:, 0] - e1[:, 0] * e2[:, 2]
    nz = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    third = 0.5 * np.sqrt(nx * nx + nz * nz + ny * ny) / 3.0
    out = np.zeros(len(unit))
    np.add.at(out, faces.reshape(-1), np.repeat(third, 3))
    return out


def shore(offsets: np.ndarray, neighbours: np.ndarray, sea: np.ndarray) -> np.ndarray:
    """1 a sea vertex with a land neighbour, 2 a sea vertex without, 0 land."""
    v = np.repeat(np.arange(len(offsets) - 1), np.diff(offsets))
    coast = np.zeros(len(sea), bool)
    np.logical_or.at(coast, v, ~sea[neighbours])
    return np.where(sea, np.where(coast, 1, 2), 0).astype(np.uint8)


def priority_flood(offsets, neighbours, h, state):  # type: ignore[no-untyped-def]
    """Barnes' improved priority-flood with Python's heap on (level, id) and a FIFO pit
    queue: (W, parent, order) as the kernel gives them."""
    import heapq
    from collections import deque

    nv = len(h)
    W = [float(x) for x in h]
    parent = [-1] * nv
    closed = [bool(s) for s in state]
    heap = [(W[v], v) for v in range(nv) if state[v] == 1]
    heapq.heapify(heap)
    pit: deque[int] = deque()
    order = []
    while heap or pit:
        c = pit.popleft() if pit else heapq.heappop(heap)[1]
        order.append(c)
        for k in range(offsets[c], offsets[c + 1]):
            n = int(neighbours[k])
            if closed[n]:
                continue
            closed[n] = True
            parent[n] = c
            if h[n] <= W[c]:
                W[n] = W[c]
                pit.append(n)
            else:
                W[n] = float(h[n])
                heapq.heappush(heap, (W[n], n))
    return np.array(W), np.array(parent, np.int64), np.array(order, np.int64)


def _chord(unit: np.ndarray, a: int, b: int) -> float:
    dx, dy, dz = (float(unit[a, k]) - float(unit[b, k]) for k in range(3))
    return float(np.sqrt(dx * dx + dz * dz + dy * dy))


def receivers(offsets, neighbours, unit, W, parent):  # type: ignore[no-untyped-def]
    """The steepest lower neighbour on W (ties: the first, the lowest id), else the flood's
    parent, else the vertex itself; and the chord to it."""
    nv = len(W)
    recv = np.arange(nv, dtype=np.int64)
    length = np.zeros(nv)
    for v in range(nv):
        if parent[v] < 0:
            continue
        best, slope = -1, 0.0
        for k in range(offsets[v], offsets[v + 1]):
            n = int(neighbours[k])
            if W[n] < W[v]:
                s = (W[v] - W[n]) / _chord(unit, v, n)
                if best < 0 or s > slope:
                    best, slope = n, s
        if best < 0:
            best = int(parent[v])
        recv[v], length[v] = best, _chord(unit, v, best)
    return recv, length


def accumulate(order, recv, weights):  # type: ignore[no-untyped-def]
    """Each vertex's weight plus its donors', last of ``order`` first."""
    acc = np.array(weights, dtype=np.float64)
    for v in reversed(order.tolist()):
        if recv[v] != v:
            acc[recv[v]] = acc[recv[v]] + acc[v]
    return acc


def stream_power(order, recv, length, acc, fixed, k_dt, m, base, h):  # type: ignore[no-untyped-def]
    """Braun and Willett's implicit step (n = 1) in the flood's order."""
    from planetbake import fmath

    h = np.array(h, dtype=np.float64)
    for v in order.tolist():
        r = int(recv[v])
        if r == v or fixed[v] or not length[v] > 0.0:
            continue
        hr = h[r] if h[r] > base else base
        if not h[v] > hr:
            continue
        a = acc[v] if acc[v] > 0.0 else 0.0
        am = float(np.sqrt(a)) if m == 0.5 else float(fmath.power(a, m))
        f = k_dt * am / length[v]
        h[v] = (h[v] + f * hr) / (1.0 + f)
    return h


def thermal(offsets, neighbours, length, fixed, radius, tan_talus, rate, sweeps, h):  # type: ignore[no-untyped-def]
    """Jacobi sweeps of thermal erosion: every give from the heights before the sweep,
    then each vertex gathers its neighbours' in neighbour order."""
    h = np.array(h, dtype=np.float64)
    nv = len(h)
    for _ in range(sweeps):
        give, total = np.zeros(nv), np.zeros(nv)
        for v in range(nv):
            tot = top = 0.0
            if not fixed[v]:
                for k in range(offsets[v], offsets[v + 1]):
                    n = int(neighbours[k])
                    if fixed[n]:
                        continue
                    e = h[v] - h[n] - tan_talus * (radius * length[k])
                    if e > 0.0:
                        tot = tot + e
                        top = max(top, e)
            total[v], give[v] = tot, rate * top * 0.5
        nxt = h.copy()
        for v in range(nv):
            if fixed[v]:
                continue
            x = h[v] - give[v] if total[v] > 0.0 else h[v]
            for k in range(offsets[v], offsets[v + 1]):
                u = int(neighbours[k])
                if fixed[u] or not total[u] > 0.0:
                    continue
                e = h[u] - h[v] - tan_talus * (radius * length[k])
                if e > 0.0:
                    x = x + give[u] * (e / total[u])
            nxt[v] = x
        h = nxt
    return h


def steepness(offsets, neighbours, length, h, radius):  # type: ignore[no-untyped-def]
    """The steepest |dh| / (radius * chord) over each vertex's edges, at most 1."""
    v = np.repeat(np.arange(len(h)), np.diff(offsets))
    s = np.abs(h[neighbours] - h[v]) / (radius * length)
    top = np.maximum(np.maximum.reduceat(s, offsets[:-1]), 0.0)
    return np.minimum(top, 1.0)


def downstream_max(order, recv, values):  # type: ignore[no-untyped-def]
    """Each value raised to its receiver's, in the flood's order (receivers first)."""
    out = np.array(values, dtype=np.float64)
    for v in order.tolist():
        r = int(recv[v])
        if r != v and out[r] > out[v]:
            out[v] = out[r]
    return out


def components(offsets, neighbours, mask):  # type: ignore[no-untyped-def]
    """Connected components of the masked vertices, numbered in order of their smallest
    vertex (a breadth-first search from each unlabelled one); -1 elsewhere."""
    from collections import deque

    label = np.full(len(mask), -1, np.int64)
    count = 0
    for s in range(len(mask)):
        if not mask[s] or label[s] >= 0:
            continue
        label[s] = count
        queue = deque([s])
        while queue:
            u = queue.popleft()
            for n in neighbours[offsets[u] : offsets[u + 1]].tolist():
                if mask[n] and label[n] < 0:
                    label[n] = count
                    queue.append(n)
        count += 1
    return label


# --- icosphere point location (assets.c::pb_locate_faces) ---------------------------


def _unit_sum(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """normalize(a + b) for rows (n, 3), summed as ``_split`` sums: the same bits."""
    x = a + b
    length = np.sqrt(x[:, 0] * x[:, 0] + x[:, 2] * x[:, 2] + x[:, 1] * x[:, 1])
    return x / length[:, None]


def _side(d: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """det(p, q, d) per row: > 0 where ``d`` lies left of the great circle p -> q."""
    from planetbake.geometry.vectors import dot

    return dot(d, np.cross(p, q))


def locate(dirs: np.ndarray, level: int) -> np.ndarray:
    """The face (n,) int64 of the level-``level`` icosphere each direction points into.

    dirs: (n, 3) directions (any length but 0). Descends the subdivision from
    the icosahedron: face i of a level has children 4i .. 4i + 3 (see
    ``subdivide``), whose edges lie on great circles through the midpoints, so
    the four children tile their parent's cone exactly and a ray from the
    centre meets the face it is located in however far each vertex was moved
    along its own radius. O(n * level) work, no search over faces; a direction
    on an edge goes to one of its faces (the same one every run).
    """
    from planetbake.geometry.icosphere import icosahedron
    from planetbake.geometry.vectors import dot

    d = np.asarray(dirs, dtype=np.float64).reshape(-1, 3)

    base = icosahedron()
    corners = base.vertices[base.faces]  # (20, 3, 3)
    # Level 0: the face whose three edge planes d is most inside of.
    edges = np.cross(corners, np.roll(corners, -1, axis=1))  # (20, 3, 3): a x b, b x c, c x a
    inside = dot(d[:, None, None, :], edges[None]).min(axis=2)
    face = np.argmax(inside, axis=1).astype(np.int64)
    a, b, c = (corners[face, k] for k in range(3))
    for _ in range(level):
        ab, bc, ca = _unit_sum(a, b), _unit_sum(b, c), _unit_sum(c, a)
        # Children (a, ab, ca), (b, bc, ab), (c, ca, bc) lie left of their
        # inner edge; the middle child (ab, bc, ca) right of all three.
        s = np.stack([_side(d, ab, ca), _side(d, bc, ab), _side(d, ca, bc)], axis=1)
        k = np.argmax(s, axis=1)
        k = np.where(s[np.arange(len(d)), k] > 0, k, 3)
        face = 4 * face + k
        na = np.choose(k[:, None], [a, b, c, ab])
        nb = np.choose(k[:, None], [ab, bc, ca, bc])
        nc = np.choose(k[:, None], [ca, ab, bc, ca])
        a, b, c = na, nb, nc
    return face


def locate_weights(dirs: np.ndarray, level: int) -> tuple[np.ndarray, np.ndarray]:
    """``locate``'s faces and the barycentric weights (n, 3) on the located face's unit
    corners (the level's vertices, in its faces' order): d.(b x c), d.(c x a), d.(a x b)
    over their sum."""
    from planetbake.geometry.icosphere import icosphere

    d = np.asarray(dirs, dtype=np.float64).reshape(-1, 3)
    face = locate(d, level)
    s = icosphere(level)
    a, b, c = (s.vertices[s.faces[face, k]] for k in range(3))
    w = np.stack([_side(d, b, c), _side(d, c, a), _side(d, a, b)], axis=1)
    return face, w / ((w[:, 0] + w[:, 1]) + w[:, 2])[:, None]


def tile_rings(faces: np.ndarray, nv: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``_native.tiles.tile_rings`` as a plain walk: each vertex's faces by half-edge
    (the face holding v -> w, w the corner after v), started at the face whose corner
    before v is v's smallest neighbour, stepping to the face holding v -> (the corner
    before v); the neighbour of each step is that corner."""
    after: list[dict[int, tuple[int, int]]] = [{} for _ in range(nv)]
    for f, (a, b, c) in enumerate(faces.tolist()):
        for v, w, u in ((a, b, c), (b, c, a), (c, a, b)):
            after[v][w] = (f, u)  # face f holds v -> w; u is the corner before v
    offsets, ring, nbr = [0], [], []
    for v in range(nv):
        before = {u: (f, w) for w, (f, u) in after[v].items()}
        u = min(before)
        f = before[u][0]
        for _ in range(len(after[v])):
            ring.append(f)
            nbr.append(u)
            f, u = after[v][u]
        offsets.append(len(ring))
    return np.array(offsets, np.int64), np.array(ring, np.int64), np.array(nbr, np.int64)
