/* The mesh graph's kernels (terrain/climate.py, terrain/erosion.py, terrain/water.py):
 * the graph of a closed mesh, the distances over it (moisture from the ocean, its rain
 * shadow), priority-flood, flow and erosion on it, lakes and river ribbons.
 *
 * The graph is the finest level's icosphere: vertices and the edges of its faces,
 * as CSR lists (offsets (V + 1,), neighbours sorted by id). Every kernel here is
 * sequential and visits vertices and neighbours in a fixed order, and every
 * priority queue breaks ties of its key by the vertex id: the results are the
 * same bits on every CPU, whatever the thread count (no kernel here is threaded).
 *
 * Edge lengths are chords of the unit sphere, |u - v| with the products summed
 * x, z, y (pb_dot_xzy), as tests/references.py writes them. */
#include "pb.h"

/* ------------------------------------------------------------- the graph */

/* adjacency (erosion.py: surface): offsets (nv + 1,) and neighbours (3 nf,) of a closed
 * triangle mesh: the vertices its faces join to each vertex, each once, sorted by id.
 * Returns 0, -1 for a face index out of range, -3 when a vertex's neighbours are not
 * its outgoing half-edges' ends once each (not a closed 2-manifold). */
PB_API int pb_adjacency(const int64_t *faces, int64_t nf, int64_t nv, int64_t *offsets,
                        int64_t *neighbours) {
    memset(offsets, 0, (size_t)(nv + 1) * sizeof(int64_t));
    for (int64_t f = 0; f < 3 * nf; f++) {
        int64_t a = faces[f];
        if (a < 0 || a >= nv) return -1;
        offsets[a + 1]++;
    }
    for (int64_t v = 0; v < nv; v++) offsets[v + 1] += offsets[v];
    int64_t *fill = (int64_t *)malloc((size_t)(nv > 0 ? nv : 1) * sizeof(int64_t));
    if (!fill) return -2;
    memcpy(fill, offsets, (size_t)nv * sizeof(int64_t));
    for (int64_t f = 0; f < nf; f++) {
        for (int k = 0; k < 3; k++) {
            int64_t a = faces[3 * f + k], b = faces[3 * f + (k + 1) % 3];
            neighbours[fill[a]++] = b;
        }
    }
    free(fill);
    for (int64_t v = 0; v < nv; v++) { /* insertion sort: 5 or 6 entries */
        int64_t *row = neighbours + offsets[v];
        int64_t len = offsets[v + 1] - offsets[v];
        for (int64_t i = 1; i < len; i++) {
            int64_t x = row[i], j = i - 1;
            while (j >= 0 && row[j] > x) {
                row[j + 1] = row[j];
                j--;
            }
            row[j + 1] = x;
        }
        for (int64_t i = 1; i < len; i++)
            if (row[i] == row[i - 1]) return -3;
    }
    return 0;
}

PB_INLINE double chord(const double *unit, int64_t a, int64_t b) {
    double dx = unit[3 * a] - unit[3 * b], dy = unit[3 * a + 1] - unit[3 * b + 1];
    double dz = unit[3 * a + 2] - unit[3 * b + 2];
    return sqrt(pb_dot_xzy(dx, dy, dz, dx, dy, dz));
}

/* edge_lengths: length[k] the unit chord of edge k of the CSR lists (v -> nb[k]). */
PB_API int pb_edge_lengths(int64_t nv, const int64_t *off, const int64_t *nb, const double *unit,
                           double *length) {
    for (int64_t v = 0; v < nv; v++)
        for (int64_t k = off[v]; k < off[v + 1]; k++) length[k] = chord(unit, v, nb[k]);
    return 0;
}

/* shore (erosion.py: flood): state[v] = 1 for a sea vertex (sea[v] != 0) with a land
 * neighbour, 2 for one without, 0 for land; returns the number of shore vertices. */
PB_API int64_t pb_shore(int64_t nv, const int64_t *off, const int64_t *nb, const uint8_t *sea,
                        uint8_t *state) {
    int64_t count = 0;
    for (int64_t v = 0; v < nv; v++) {
        uint8_t s = 0;
        if (sea[v]) {
            s = 2;
            for (int64_t k = off[v]; k < off[v + 1]; k++)
                if (!sea[nb[k]]) {
                    s = 1;
                    count++;
                    break;
                }
        }
        state[v] = s;
    }
    return count;
}

/* steepness (water.py: rivers): out[v] = the largest |h[n] - h[v]| / (radius *
 * length[k]) over v's edges k, at most 1. */
PB_API int pb_steepness(int64_t nv, const int64_t *off, const int64_t *nb, const double *length,
                        const double *h, double radius, double *out) {
    for (int64_t v = 0; v < nv; v++) {
        double top = 0.0;
        for (int64_t k = off[v]; k < off[v + 1]; k++) {
            double s = fabs(h[nb[k]] - h[v]) / (radius * length[k]);
            if (s > top) top = s;
        }
        out[v] = top < 1.0 ? top : 1.0;
    }
    return 0;
}

/* vertex_areas (erosion.py): out[v] = a third of the area of each face (a, b, c) of v,
 * |(b - a) x (c - a)| / 2, added in face order from 0. */
PB_API int pb_vertex_areas(int64_t nv, const double *unit, const int64_t *faces, int64_t nf,
                           double *out) {
    for (int64_t v = 0; v < nv; v++) out[v] = 0.0;
    for (int64_t f = 0; f < nf; f++) {
        int64_t a = faces[3 * f], b = faces[3 * f + 1], c = faces[3 * f + 2];
        if (a < 0 || a >= nv || b < 0 || b >= nv || c < 0 || c >= nv) return -1;
        double e1x = unit[3 * b] - unit[3 * a], e1y = unit[3 * b + 1] - unit[3 * a + 1];
        double e1z = unit[3 * b + 2] - unit[3 * a + 2];
        double e2x = unit[3 * c] - unit[3 * a], e2y = unit[3 * c + 1] - unit[3 * a + 1];
        double e2z = unit[3 * c + 2] - unit[3 * a + 2];
        double nx = e1y * e2z - e1z * e2y, ny = e1z * e2x - e1x * e2z, nz = e1x * e2y - e1y * e2x;
        double third = 0.5 * sqrt(pb_dot_xzy(nx, ny, nz, nx, ny, nz)) / 3.0;
        out[a] = out[a] + third;
        out[b] = out[b] + third;
        out[c] = out[c] + third;
    }
    return 0;
}

/* ------------------------------------------------------------- a binary heap on (key, id) */

/* (key, id) pairs held inline: the flood's and Dijkstra's queue, ordered by key, then
 * id (a total order: what pops, and when, does not depend on the heap's layout).
 * Keeping the keys beside the ids spares each comparison two loads from a
 * vertex-sized array: at level 8 the flood took half the time of a heap of ids. ``pos`` (by vertex:
 * index in the heap, or -1) is kept when not NULL, for a decrease of a key. Pop moves
 * the hole to a leaf along the lesser children, then sifts the last item up there. */
typedef struct {
    double k;
    int64_t v;
} pq_item;

typedef struct {
    pq_item *a;
    int64_t *pos;
    int64_t n;
} pq_t;

PB_INLINE int pq_less(pq_item x, pq_item y) { return x.k < y.k || (x.k == y.k && x.v < y.v); }

PB_INLINE void pq_put(pq_t *q, int64_t i, pq_item x) {
    q->a[i] = x;
    if (q->pos) q->pos[x.v] = i;
}

static void pq_sift_up(pq_t *q, int64_t i, pq_item x) {
    while (i > 0) {
        int64_t parent = (i - 1) >> 1;
        if (!pq_less(x, q->a[parent])) break;
        pq_put(q, i, q->a[parent]);
        i = parent;
    }
    pq_put(q, i, x);
}

static void pq_push(pq_t *q, double k, int64_t v) {
    pq_item x = {k, v};
    pq_sift_up(q, q->n++, x);
}

/* the key of v (in the heap) lowered to k */
static void pq_decrease(pq_t *q, double k, int64_t v) {
    pq_item x = {k, v};
    pq_sift_up(q, q->pos[v], x);
}

static int64_t pq_pop(pq_t *q) {
    int64_t top = q->a[0].v;
    if (q->pos) q->pos[top] = -1;
    q->n--;
    if (q->n > 0) {
        pq_item last = q->a[q->n];
        int64_t i = 0;
        for (;;) {
            int64_t c = 2 * i + 1;
            if (c >= q->n) break;
            if (c + 1 < q->n && pq_less(q->a[c + 1], q->a[c])) c++;
            pq_put(q, i, q->a[c]);
            i = c;
        }
        pq_sift_up(q, i, last);
    }
    return top;
}

/* ------------------------------------------------------------- distances (moisture) */

/* dijkstra (climate.py: ocean_distance): dist[v] = the least cost of a path from a
 * source (source[v] != 0, cost 0) to v over the graph, +inf where none reaches.
 * An edge u -> v costs c * (1 + upwind * max(0, -w(u) . (v - u) / c)) +
 * uphill * max(0, height[v] - height[u]), c its chord; w (nv, 3) the wind at
 * each vertex (unit tangent or zero), or NULL with upwind 0 and height NULL with
 * uphill 0. The queue is keyed (dist, id). */
PB_API int pb_dijkstra(int64_t nv, const int64_t *off, const int64_t *nb, const double *unit,
                       const uint8_t *source, const double *wind, const double *height,
                       double upwind, double uphill, double *dist) {
    pq_t h;
    h.a = (pq_item *)malloc((size_t)(nv > 0 ? nv : 1) * sizeof(pq_item));
    h.pos = (int64_t *)malloc((size_t)(nv > 0 ? nv : 1) * sizeof(int64_t));
    uint8_t *done = (uint8_t *)calloc((size_t)(nv > 0 ? nv : 1), 1);
    if (!h.a || !h.pos || !done) {
        free(h.a);
        free(h.pos);
        free(done);
        return -2;
    }
    h.n = 0;
    for (int64_t v = 0; v < nv; v++) {
        h.pos[v] = -1;
        dist[v] = source[v] ? 0.0 : INFINITY;
    }
    for (int64_t v = 0; v < nv; v++) {
        if (!source[v]) continue;
        int inner = 1; /* a source whose neighbours are all sources relaxes nothing */
        for (int64_t k = off[v]; k < off[v + 1] && inner; k++) inner = source[nb[k]] != 0;
        if (inner) done[v] = 1;
        else pq_push(&h, 0.0, v);
    }
    while (h.n > 0) {
        int64_t u = pq_pop(&h);
        done[u] = 1;
        for (int64_t k = off[u]; k < off[u + 1]; k++) {
            int64_t v = nb[k];
            if (done[v]) continue;
            double c = chord(unit, u, v);
            double cost = c;
            if (wind != NULL && upwind != 0.0 && c > 0.0) {
                double dx = unit[3 * v] - unit[3 * u], dy = unit[3 * v + 1] - unit[3 * u + 1];
                double dz = unit[3 * v + 2] - unit[3 * u + 2];
                double along = pb_dot_xzy(wind[3 * u], wind[3 * u + 1], wind[3 * u + 2], dx, dy, dz) / c;
                double against = -along > 0.0 ? -along : 0.0;
                cost = c * (1.0 + upwind * against);
            }
            if (height != NULL && uphill != 0.0) {
                double rise = height[v] - height[u];
                if (rise > 0.0) cost = cost + uphill * rise;
            }
            double d = dist[u] + cost;
            if (d < dist[v]) {
                dist[v] = d;
                if (h.pos[v] < 0) pq_push(&h, d, v);
                else pq_decrease(&h, d, v);
            }
        }
    }
    free(h.a);
    free(h.pos);
    free(done);
    return 0;
}

/* ------------------------------------------------------------- priority-flood */

/* priority_flood (erosion.py: flood): Barnes, Lehman and Mulla's (2014) improved
 * priority-flood over the graph. state[v]: 0 open, 1 an outlet (its filled level is
 * its height), 2 closed (never visited: the sea's interior). Outlets are queued
 * keyed (height, id); the lowest is taken, each open neighbour n closed and given
 * W[n] = max(h[n], W[c]) and parent[n] = c: a neighbour no higher than W[c] goes on
 * a FIFO "pit" queue drained before the heap (depression cells never pay the heap's
 * log). order[] gets every visited vertex as it is taken: W is non-decreasing
 * along it and a vertex comes after its parent. Returns the count in order;
 * unvisited vertices keep W = h and parent -1. */
PB_API int64_t pb_priority_flood(int64_t nv, const int64_t *off, const int64_t *nb,
                                 const double *h, const uint8_t *state, double *W,
                                 int64_t *parent, int64_t *order) {
    pq_t q;
    q.n = 0;
    q.pos = NULL;
    q.a = (pq_item *)malloc((size_t)(nv > 0 ? nv : 1) * sizeof(pq_item));
    int64_t *pit = (int64_t *)malloc((size_t)(nv > 0 ? nv : 1) * sizeof(int64_t));
    uint8_t *closed = (uint8_t *)malloc((size_t)(nv > 0 ? nv : 1));
    if (!q.a || !pit || !closed) {
        free(q.a);
        free(pit);
        free(closed);
        return -2;
    }
    for (int64_t v = 0; v < nv; v++) {
        W[v] = h[v];
        parent[v] = -1;
        closed[v] = state[v] != 0;
    }
    for (int64_t v = 0; v < nv; v++)
        if (state[v] == 1) pq_push(&q, W[v], v);
    int64_t head = 0, tail = 0, count = 0;
    while (q.n > 0 || head < tail) {
        int64_t c = head < tail ? pit[head++] : pq_pop(&q);
        order[count++] = c;
        for (int64_t k = off[c]; k < off[c + 1]; k++) {
            int64_t n = nb[k];
            if (closed[n]) continue;
            closed[n] = 1;
            parent[n] = c;
            if (h[n] <= W[c]) {
                W[n] = W[c];
                pit[tail++] = n;
            } else {
                W[n] = h[n];
                pq_push(&q, W[n], n);
            }
        }
        if (head == tail) head = tail = 0;
    }
    free(q.a);
    free(pit);
    free(closed);
    return count;
}

/* receivers (erosion.py: flood): recv[v] the neighbour n with W[n] < W[v] of the
 * steepest descent (W[v] - W[n]) / chord, ties to the lowest id; where no
 * neighbour is lower (a flat, a lake), the flood's parent; outlets and unvisited
 * vertices (parent -1) receive themselves. length[v]: the chord to recv[v]. */
PB_API int pb_receivers(int64_t nv, const int64_t *off, const int64_t *nb, const double *unit,
                        const double *W, const int64_t *parent, int64_t *recv, double *length) {
    for (int64_t v = 0; v < nv; v++) {
        int64_t best = -1;
        double best_slope = 0.0, best_len = 0.0;
        if (parent[v] >= 0) {
            for (int64_t k = off[v]; k < off[v + 1]; k++) {
                int64_t n = nb[k];
                if (!(W[n] < W[v])) continue;
                double c = chord(unit, v, n);
                double s = (W[v] - W[n]) / c;
                if (best < 0 || s > best_slope) {
                    best = n;
                    best_slope = s;
                    best_len = c;
                }
            }
            if (best < 0) {
                best = parent[v];
                best_len = chord(unit, v, best);
            }
        } else {
            best = v;
        }
        recv[v] = best;
        length[v] = best_len;
    }
    return 0;
}

/* accumulate (erosion.py): acc (weights in, totals out): every vertex of order,
 * last first, adds its total to its receiver's (the reverse of the flood's order
 * is a topological order of the receiver tree). */
PB_API int pb_accumulate(int64_t count, const int64_t *order, const int64_t *recv, double *acc) {
    for (int64_t i = count - 1; i >= 0; i--) {
        int64_t v = order[i], r = recv[v];
        if (r != v) acc[r] = acc[r] + acc[v];
    }
    return 0;
}

/* downstream_max (water.py: rivers): values[v] = max(values[v], values[recv[v]]) in
 * the flood's order (every receiver first), so values never rise downstream. */
PB_API int pb_downstream_max(int64_t count, const int64_t *order, const int64_t *recv,
                             double *values) {
    for (int64_t i = 0; i < count; i++) {
        int64_t v = order[i], r = recv[v];
        if (r != v && values[r] > values[v]) values[v] = values[r];
    }
    return 0;
}

/* stream_power (erosion.py: erode): one implicit step of the stream-power law
 * dh/dt = -K A^m S (n = 1; Braun and Willett 2013), in the flood's order (every
 * receiver before its donors): h[v] = (h[v] + F h'[r]) / (1 + F),
 * F = k_dt * acc[v]^m / length[v], with h'[r] at least ``base`` (the sea: land never
 * erodes below it). Outlets, fixed vertices and vertices no higher than their
 * receiver (lakes, flats) keep their height. m = 0.5 takes sqrt (exact); other m
 * planetbake's pow. */
PB_API int pb_stream_power(int64_t count, const int64_t *order, const int64_t *recv,
                           const double *length, const double *acc, const uint8_t *fixed,
                           double k_dt, double m, double base, double *h) {
    for (int64_t i = 0; i < count; i++) {
        int64_t v = order[i], r = recv[v];
        if (r == v || fixed[v] || !(length[v] > 0.0)) continue;
        double hr = h[r] > base ? h[r] : base;
        if (!(h[v] > hr)) continue;
        double a = acc[v] > 0.0 ? acc[v] : 0.0;
        double am = m == 0.5 ? sqrt(a) : pb_pow1(a, m);
        double f = k_dt * am / length[v];
        h[v] = (h[v] + f * hr) / (1.0 + f);
    }
    return 0;
}

/* thermal (erosion.py: erode): ``sweeps`` Jacobi sweeps of thermal erosion. For each
 * vertex v not fixed, its excess over each neighbour n not fixed is
 * e = h[v] - h[n] - tan_talus * radius * length (the edge's unit chord; positive: steeper than the talus
 * angle); v gives rate * max(e) / 2, shared among those neighbours in proportion
 * to e. Every vertex's give is computed from the heights before the sweep
 * (give, total), then each vertex gathers what its neighbours give it, in
 * neighbour order: the result does not depend on the order of the vertices.
 * give, total and next are (nv,) scratch. */
PB_API int pb_thermal(int64_t nv, const int64_t *off, const int64_t *nb, const double *length,
                      const uint8_t *fixed, double radius, double tan_talus, double rate,
                      int64_t sweeps, double *h, double *give, double *total, double *next) {
    for (int64_t s = 0; s < sweeps; s++) {
        for (int64_t v = 0; v < nv; v++) {
            double tot = 0.0, top = 0.0;
            if (!fixed[v]) {
                for (int64_t k = off[v]; k < off[v + 1]; k++) {
                    int64_t n = nb[k];
                    if (fixed[n]) continue;
                    double e = h[v] - h[n] - tan_talus * (radius * length[k]);
                    if (e > 0.0) {
                        tot = tot + e;
                        if (e > top) top = e;
                    }
                }
            }
            total[v] = tot;
            give[v] = rate * top * 0.5;
        }
        for (int64_t v = 0; v < nv; v++) {
            double x = h[v];
            if (!fixed[v]) {
                if (total[v] > 0.0) x = x - give[v];
                for (int64_t k = off[v]; k < off[v + 1]; k++) {
                    int64_t u = nb[k];
                    if (fixed[u] || !(total[u] > 0.0)) continue;
                    double e = h[u] - h[v] - tan_talus * (radius * length[k]);
                    if (e > 0.0) x = x + give[u] * (e / total[u]);
                }
            }
            next[v] = x;
        }
        memcpy(h, next, (size_t)nv * sizeof(double));
    }
    return 0;
}

/* components (water.py: lakes): label[v] = the component (0, 1, ... in order of
 * each component's smallest vertex) of the vertices with mask[v] != 0, joined by
 * the graph's edges; -1 elsewhere. Returns the number of components. */
PB_API int64_t pb_components(int64_t nv, const int64_t *off, const int64_t *nb, const uint8_t *mask,
                             int64_t *label) {
    int64_t *stack = (int64_t *)malloc((size_t)(nv > 0 ? nv : 1) * sizeof(int64_t));
    if (!stack) return -2;
    for (int64_t v = 0; v < nv; v++) label[v] = -1;
    int64_t count = 0;
    for (int64_t s = 0; s < nv; s++) {
        if (!mask[s] || label[s] >= 0) continue;
        int64_t top = 0;
        stack[top++] = s;
        label[s] = count;
        while (top > 0) {
            int64_t u = stack[--top];
            for (int64_t k = off[u]; k < off[u + 1]; k++) {
                int64_t n = nb[k];
                if (mask[n] && label[n] < 0) {
                    label[n] = count;
                    stack[top++] = n;
                }
            }
        }
        count++;
    }
    free(stack);
    return count;
}

/* ------------------------------------------------------------- river ribbons */

/* The cross-section of a ribbon at centre p (scene units) flowing along t: its
 * left and right corners p +- s * half, s = normalize(up x t), up = p / |p|. */
PB_INLINE void section(const double *p, const double *t, double half, double *left, double *right) {
    double ux, uy, uz;
    pb_unit(p[0], p[1], p[2], &ux, &uy, &uz);
    double sx = uy * t[2] - uz * t[1], sy = uz * t[0] - ux * t[2], sz = ux * t[1] - uy * t[0];
    pb_unit(sx, sy, sz, &sx, &sy, &sz);
    left[0] = p[0] + sx * half;
    left[1] = p[1] + sy * half;
    left[2] = p[2] + sz * half;
    right[0] = p[0] - sx * half;
    right[1] = p[1] - sy * half;
    right[2] = p[2] - sz * half;
}

PB_INLINE void put_triangle(float *pos, float *nrm, int64_t t, const double *a, const double *b,
                            const double *c) {
    const double *corner[3] = {a, b, c};
    double e1x = b[0] - a[0], e1y = b[1] - a[1], e1z = b[2] - a[2];
    double e2x = c[0] - a[0], e2y = c[1] - a[1], e2z = c[2] - a[2];
    double nx = e1y * e2z - e1z * e2y, ny = e1z * e2x - e1x * e2z, nz = e1x * e2y - e1y * e2x;
    pb_unit(nx, ny, nz, &nx, &ny, &nz);
    for (int k = 0; k < 3; k++) {
        float *p = pos + 9 * t + 3 * k, *q = nrm + 9 * t + 3 * k;
        p[0] = (float)corner[k][0];
        p[1] = (float)corner[k][1];
        p[2] = (float)corner[k][2];
        q[0] = (float)nx;
        q[1] = (float)ny;
        q[2] = (float)nz;
    }
}

/* ribbons (water.py: river_mesh): two triangles per river segment v -> recv[v]
 * (segment[i] = v), a soup: positions and normals (6 nseg, 3) float32, corners
 * (a b c) (a c d) with a b the upstream cross-section (left, right seen down the
 * flow from outside) and c d the downstream one, counter-clockwise seen from
 * outside, each triangle its face normal. A vertex's cross-section is centred on
 * unit[v] * alt[v] with width[v], across the direction from its main donor
 * (donor[v], or v itself at a head) to its receiver; a segment ending at a vertex
 * that is no river's (the sea, a lake: river[r] == 0) ends in a cross-section
 * of its own, across the segment, with the segment's width, at alt[r]. Where the
 * river bends by more than 90 degrees the downstream pair is swapped, so no quad
 * twists. */
PB_API int pb_ribbons(int64_t nseg, const int64_t *segment, int64_t nv, const int64_t *recv,
                      const int64_t *donor, const uint8_t *river, const double *unit,
                      const double *alt, const double *width, float *positions, float *normals) {
    for (int64_t i = 0; i < nseg; i++) {
        int64_t v = segment[i];
        if (v < 0 || v >= nv) return -1;
        int64_t r = recv[v];
        if (r < 0 || r >= nv || r == v) return -1;
        double pv[3], pr[3], t[3];
        for (int k = 0; k < 3; k++) {
            pv[k] = unit[3 * v + k] * alt[v];
            pr[k] = unit[3 * r + k] * alt[r];
        }
        /* v's own cross-section: across (receiver - main donor) */
        int64_t d = donor[v] >= 0 && donor[v] < nv ? donor[v] : v;
        for (int k = 0; k < 3; k++) t[k] = pr[k] - unit[3 * d + k] * alt[d];
        double lv[3], rv[3], lr[3], rr[3];
        section(pv, t, 0.5 * width[v], lv, rv);
        if (river[r]) {
            int64_t dr = donor[r] >= 0 && donor[r] < nv ? donor[r] : r;
            int64_t rr_ = recv[r];
            double tr[3];
            for (int k = 0; k < 3; k++) tr[k] = unit[3 * rr_ + k] * alt[rr_] - unit[3 * dr + k] * alt[dr];
            if (rr_ == r) {
                for (int k = 0; k < 3; k++) tr[k] = pr[k] - pv[k];
            }
            section(pr, tr, 0.5 * width[r], lr, rr);
        } else {
            double ts[3] = {pr[0] - pv[0], pr[1] - pv[1], pr[2] - pv[2]};
            section(pr, ts, 0.5 * width[v], lr, rr);
        }
        /* A sharp bend (over 90 degrees between the two cross-sections) would twist the
         * quad into a bow tie: the downstream pair is then taken the other way round. */
        double side = (lv[0] - rv[0]) * (lr[0] - rr[0]) + (lv[2] - rv[2]) * (lr[2] - rr[2]) +
                      (lv[1] - rv[1]) * (lr[1] - rr[1]);
        if (side < 0.0) {
            for (int k = 0; k < 3; k++) {
                double x = lr[k];
                lr[k] = rr[k];
                rr[k] = x;
            }
        }
        put_triangle(positions, normals, 2 * i, lv, rv, rr);
        put_triangle(positions, normals, 2 * i + 1, lv, rr, lr);
    }
    return 0;
}
