/* Asset kernels (assets/lod.py, assets/placement.py, assets/_common.py): the
 * nearest face of each point, the Poisson darts on the sphere, the icosphere
 * face under a direction and flat-shaded soups of triangles. */
#include "pb.h"

#define WIDEN (1.0 + 1e-12) /* the squared pruning bound, widened against rounding */


/* lod.closest_on_triangles for p and
 * triangle t of tri (m, 3, 3), fallback to the corners included. */
PB_INLINE double triangle_distance(double px, double py, double pz,
                                                                      const double *tri, int64_t t) {
    const double *v = tri + 9 * t;
    double ax = v[0], ay = v[1], az = v[2], bx = v[3], by = v[4], bz = v[5], cx = v[6], cy = v[7], cz = v[8];
    double abx = bx - ax, aby = by - ay, abz = bz - az;
    double acx = cx - ax, acy = cy - ay, acz = cz - az;
    double apx = px - ax, apy = py - ay, apz = pz - az;
    double d1 = pb_dot_xzy(abx, aby, abz, apx, apy, apz), d2 = pb_dot_xzy(acx, acy, acz, apx, apy, apz);
    double bpx = px - bx, bpy = py - by, bpz = pz - bz;
    double d3 = pb_dot_xzy(abx, aby, abz, bpx, bpy, bpz), d4 = pb_dot_xzy(acx, acy, acz, bpx, bpy, bpz);
    double cpx = px - cx, cpy = py - cy, cpz = pz - cz;
    double d5 = pb_dot_xzy(abx, aby, abz, cpx, cpy, cpz), d6 = pb_dot_xzy(acx, acy, acz, cpx, cpy, cpz);
    double vc = d1 * d4 - d3 * d2, vb = d5 * d2 - d1 * d6, va = d3 * d6 - d5 * d4;
    double qx, qy, qz;
    if (d1 <= 0 && d2 <= 0) {
        qx = ax, qy = ay, qz = az;
    } else if (d3 >= 0 && d4 <= d3) {
        qx = bx, qy = by, qz = bz;
    } else if (vc <= 0 && d1 >= 0 && d3 <= 0) {
        double w = d1 / (d1 - d3);
        qx = ax + abx * w, qy = ay + aby * w, qz = az + abz * w;
    } else if (d6 >= 0 && d5 <= d6) {
        qx = cx, qy = cy, qz = cz;
    } else if (vb <= 0 && d2 >= 0 && d6 <= 0) {
        double w = d2 / (d2 - d6);
        qx = ax + acx * w, qy = ay + acy * w, qz = az + acz * w;
    } else if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0) {
        double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        qx = bx + (cx - bx) * w, qy = by + (cy - by) * w, qz = bz + (cz - bz) * w;
    } else {
        double denom = 1.0 / (va + vb + vc);
        double w1 = vb * denom, w2 = vc * denom;
        qx = ax + abx * w1 + acx * w2, qy = ay + aby * w1 + acy * w2, qz = az + abz * w1 + acz * w2;
    }
    double dx = px - qx, dy = py - qy, dz = pz - qz;
    double d = sqrt(pb_dot_xzy(dx, dy, dz, dx, dy, dz));
    if (isfinite(d)) return d;
    double best = INFINITY;
    for (int k = 0; k < 3; k++) {
        double ex = v[3 * k] - px, ey = v[3 * k + 1] - py, ez = v[3 * k + 2] - pz;
        double e = sqrt(ex * ex + ey * ey + ez * ez);
        if (isnan(e)) return e;
        if (e < best) best = e;
    }
    return best;
}

/* The cells of one axis [x - rad, x + rad] meets. */
PB_INLINE void cell_span(double x, double rad, double lo, double size, int64_t dim,
                                                            int64_t *i0, int64_t *i1) {
    double a = floor((x - rad - lo) / size), b = floor((x + rad - lo) / size);
    double top = (double)(dim - 1);
    *i0 = 0;
    *i1 = dim - 1;
    if (a > 0) *i0 = (int64_t)(a < top ? a : top);
    if (b < top) *i1 = (int64_t)(b > 0.0 ? b : 0.0);
}

/* nearest_faces (assets.py): the triangle nearest each point among
 * those the bounding-sphere test keeps, found through a grid of the centroids. */
PB_API int pb_nearest_faces(const double *points, int64_t n, const double *tri, const double *centroid, int64_t m,
                     const double *reach, const double *lo, double size, const int64_t *dims,
                     const int64_t *start, const int64_t *order, double slack, int64_t *face, double *dist) {
    int64_t g0 = dims[0], g1 = dims[1], g2 = dims[2];
    if (!(size > 0) || g0 < 1 || g1 < 1 || g2 < 1) return -3;
    double rmax = 0.0;
    for (int64_t t = 0; t < m; t++)
        if (reach[t] > rmax) rmax = reach[t];
    for (int64_t i = 0; i < n; i++) {
        double px = points[3 * i], py = points[3 * i + 1], pz = points[3 * i + 2];
        double best = INFINITY, rad = size;
        int64_t x0, x1, y0, y1, z0, z1;
        for (;;) {
            double box = rad * (1.0 + 1e-6) + size * 1e-6;
            cell_span(px, box, lo[0], size, g0, &x0, &x1);
            cell_span(py, box, lo[1], size, g1, &y0, &y1);
            cell_span(pz, box, lo[2], size, g2, &z0, &z1);
            for (int64_t cx = x0; cx <= x1; cx++)
                for (int64_t cy = y0; cy <= y1; cy++)
                    for (int64_t cz = z0; cz <= z1; cz++) {
                        int64_t c = (cx * g1 + cy) * g2 + cz;
                        for (int64_t s = start[c]; s < start[c + 1]; s++) {
                            int64_t t = order[s];
                            if (t < 0 || t >= m) return -1;
                            double dx = px - centroid[3 * t], dy = py - centroid[3 * t + 1],
                                   dz = pz - centroid[3 * t + 2];
                            double d2 = dx * dx + dy * dy + dz * dz;
                            if (d2 < best) best = d2;
                        }
                    }
            int whole = x0 == 0 && y0 == 0 && z0 == 0 && x1 == g0 - 1 && y1 == g1 - 1 && z1 == g2 - 1;
            if (best <= rad * rad || whole) break;
            rad *= 2.0;
        }
        double bound = sqrt(best) + slack;
        double box = (bound + rmax) * (1.0 + 1e-6) + size * 1e-6;
        cell_span(px, box, lo[0], size, g0, &x0, &x1);
        cell_span(py, box, lo[1], size, g1, &y0, &y1);
        cell_span(pz, box, lo[2], size, g2, &z0, &z1);
        int64_t won = -1;
        double wd = NAN;
        for (int64_t cx = x0; cx <= x1; cx++)
            for (int64_t cy = y0; cy <= y1; cy++)
                for (int64_t cz = z0; cz <= z1; cz++) {
                    int64_t c = (cx * g1 + cy) * g2 + cz;
                    for (int64_t s = start[c]; s < start[c + 1]; s++) {
                        int64_t t = order[s];
                        double dx = px - centroid[3 * t], dy = py - centroid[3 * t + 1],
                               dz = pz - centroid[3 * t + 2];
                        double lim = bound + reach[t];
                        if (dx * dx + dy * dy + dz * dz <= lim * lim * WIDEN) {
                            double d = triangle_distance(px, py, pz, tri, t);
                            if (won < 0 || d < wd || (d == wd && t < won)) {
                                won = t, wd = d;
                            } else if (isnan(wd) && (!isnan(d) || t < won)) {
                                won = t, wd = d;
                            }
                        }
                    }
                }
        face[i] = won;
        dist[i] = wd;
    }
    return 0;
}

/* placement.poisson_sphere's grid cell of a unit point */
PB_INLINE int64_t dart_key(double x, double y, double z, double cell, int64_t pad,
                                                              int64_t dim) {
    int64_t c0 = (int64_t)floor((x + 1.0) / cell) + pad;
    int64_t c1 = (int64_t)floor((y + 1.0) / cell) + pad;
    int64_t c2 = (int64_t)floor((z + 1.0) / cell) + pad;
    return (c0 * dim + c1) * dim + c2;
}

/* throw_darts (assets.py): one round of darts per active point, the
 * first free one kept; cos and sin planetbake's (fmath.c). A cell
 * outside the grid is an error (-1). */
PB_API int pb_throw_darts(const double *p, int64_t t, int64_t k, const double *psi, const double *theta,
                   const int32_t *grid, int64_t cells, const int64_t *offsets, int64_t n_off, const double *pts,
                   int64_t n_pts, double r2, double cell, int64_t pad, int64_t dim, int64_t *chosen, double *picks) {
    for (int64_t i = 0; i < t; i++) {
        chosen[i] = -1;
        double px = p[3 * i], py = p[3 * i + 1], pz = p[3 * i + 2];
        /* e1 = branching.perpendicular(p): pb_unit(helper x p); e2 = p x e1 */
        double hx = fabs(px) < 0.9 ? 1.0 : 0.0, hy = 0.0, hz = fabs(px) < 0.9 ? 0.0 : 1.0;
        double ax, ay, az;
        pb_unit(hy * pz - hz * py, hz * px - hx * pz, hx * py - hy * px, &ax, &ay, &az);
        double bx = py * az - pz * ay, by = pz * ax - px * az, bz = px * ay - py * ax;
        for (int64_t j = 0; j < k; j++) {
            double cp, sp, ct, st;
            pb_sincos1(psi[i * k + j], &sp, &cp);
            pb_sincos1(theta[i * k + j], &st, &ct);
            double qx = ct * px + st * (cp * ax + sp * bx);
            double qy = ct * py + st * (cp * ay + sp * by);
            double qz = ct * pz + st * (cp * az + sp * bz);
            pb_unit(qx, qy, qz, &qx, &qy, &qz);
            int64_t key = dart_key(qx, qy, qz, cell, pad, dim);
            int good = 1;
            for (int64_t o = 0; o < n_off; o++) {
                int64_t c = key + offsets[o];
                if (c < 0 || c >= cells) return -1;
                int64_t g = grid[c];
                if (g >= 0) {
                    if (g >= n_pts) return -1;
                    double dx = pts[3 * g] - qx, dy = pts[3 * g + 1] - qy, dz = pts[3 * g + 2] - qz;
                    if (dx * dx + dz * dz + dy * dy < r2) {
                        good = 0;
                        break;
                    }
                }
            }
            if (good) {
                chosen[i] = j;
                picks[3 * i] = qx, picks[3 * i + 1] = qy, picks[3 * i + 2] = qz;
                break;
            }
        }
    }
    return 0;
}

/* admit_darts (assets.py): the darts q (m, 3) added to pts (capacity
 * rows) from row count and to the grid; returns how many, or -1 (a cell
 * outside the grid, no room). keys (m,), fresh (m,) are scratch. */
PB_API int64_t pb_admit_darts(const double *q, int64_t m, int32_t *grid, int64_t cells, const int64_t *offsets,
                       int64_t n_off, double *pts, int64_t capacity, int64_t count, double r2, double cell,
                       int64_t pad, int64_t dim, int64_t *keys, uint8_t *fresh) {
    for (int64_t i = 0; i < m; i++) {
        keys[i] = dart_key(q[3 * i], q[3 * i + 1], q[3 * i + 2], cell, pad, dim);
        if (keys[i] < 0 || keys[i] >= cells) return -1;
        fresh[i] = grid[keys[i]] > -2;
        if (fresh[i]) grid[keys[i]] = (int32_t)(-2 - i);
    }
    for (int64_t i = 0; i < m; i++) {
        if (!fresh[i]) continue;
        for (int64_t o = 0; o < n_off; o++) {
            int64_t c = keys[i] + offsets[o];
            if (c < 0 || c >= cells) return -1;
            int64_t code = grid[c];
            if (code <= -2 && -2 - code < i) {
                int64_t j = -2 - code;
                double dx = q[3 * j] - q[3 * i], dy = q[3 * j + 1] - q[3 * i + 1], dz = q[3 * j + 2] - q[3 * i + 2];
                if (dx * dx + dz * dz + dy * dy < r2) {
                    fresh[i] = 0;
                    break;
                }
            }
        }
    }
    for (int64_t i = 0; i < m; i++)
        if (grid[keys[i]] <= -2) grid[keys[i]] = -1;
    int64_t added = 0;
    for (int64_t i = 0; i < m; i++) {
        if (!fresh[i]) continue;
        int64_t row = count + added;
        if (row >= capacity) return -1;
        pts[3 * row] = q[3 * i], pts[3 * row + 1] = q[3 * i + 1], pts[3 * row + 2] = q[3 * i + 2];
        grid[keys[i]] = (int32_t)row;
        added += 1;
    }
    return added;
}

/* tests/references.py::_unit_sum of one row */
PB_INLINE void unit_sum(const double *a, const double *b, double *out) {
    double x = a[0] + b[0], y = a[1] + b[1], z = a[2] + b[2];
    double length = sqrt(x * x + z * z + y * y);
    out[0] = x / length, out[1] = y / length, out[2] = z / length;
}

/* tests/references.py::_side of one row: d . (p x q) */
PB_INLINE double side(const double *d, const double *p, const double *q) {
    return pb_dot_xzy(d[0], d[1], d[2], p[1] * q[2] - p[2] * q[1], p[2] * q[0] - p[0] * q[2], p[0] * q[1] - p[1] * q[0]);
}

typedef struct {
    const double *d, *edges, *corners;
    int64_t level;
    int64_t *face;
    double *weights;
} locate_job_t;

static void locate_range(void *ctx, int64_t first, int64_t end) {
    const locate_job_t *job = (const locate_job_t *)ctx;
    const double *d = job->d, *edges = job->edges, *corners = job->corners;
    int64_t level = job->level, *face = job->face;
    double *weights = job->weights;
    for (int64_t i = first; i < end; i++) {
        const double *di = d + 3 * i;
        int64_t f = 0;
        double top = 0.0;
        for (int64_t g = 0; g < 20; g++) {
            const double *e = edges + 9 * g;
            double low = pb_dot_xzy(di[0], di[1], di[2], e[0], e[1], e[2]);
            for (int k = 1; k < 3; k++) {
                double v = pb_dot_xzy(di[0], di[1], di[2], e[3 * k], e[3 * k + 1], e[3 * k + 2]);
                if (!isnan(low) && (isnan(v) || v < low)) low = v;
            }
            if (g == 0 || (!isnan(top) && (isnan(low) || low > top))) f = g, top = low;
        }
        double t[3][3], mid[3][3]; /* the face's corners a, b, c; midpoints ab, bc, ca */
        memcpy(t, corners + 9 * f, sizeof t);
        for (int64_t l = 0; l < level; l++) {
            unit_sum(t[0], t[1], mid[0]);
            unit_sum(t[1], t[2], mid[1]);
            unit_sum(t[2], t[0], mid[2]);
            double s[3] = {side(di, mid[0], mid[2]), side(di, mid[1], mid[0]), side(di, mid[2], mid[1])};
            int k = 0;
            double best = s[0];
            for (int j = 1; j < 3; j++)
                if (!isnan(best) && (isnan(s[j]) || s[j] > best)) k = j, best = s[j];
            if (!(best > 0)) k = 3;
            f = 4 * f + k;
            double na[3], nb[3], nc[3];
            const double *pa = k == 0 ? t[0] : k == 1 ? t[1] : k == 2 ? t[2] : mid[0];
            const double *pb = k == 0 ? mid[0] : k == 1 ? mid[1] : k == 2 ? mid[2] : mid[1];
            const double *pc = k == 0 ? mid[2] : k == 1 ? mid[0] : k == 2 ? mid[1] : mid[2];
            memcpy(na, pa, sizeof na);
            memcpy(nb, pb, sizeof nb);
            memcpy(nc, pc, sizeof nc);
            memcpy(t[0], na, sizeof na);
            memcpy(t[1], nb, sizeof nb);
            memcpy(t[2], nc, sizeof nc);
        }
        face[i] = f;
        if (weights) {
            double w0 = side(di, t[1], t[2]), w1 = side(di, t[2], t[0]), w2 = side(di, t[0], t[1]);
            double sum = (w0 + w1) + w2;
            weights[3 * i] = w0 / sum, weights[3 * i + 1] = w1 / sum, weights[3 * i + 2] = w2 / sum;
        }
    }
}

/* locate_faces (assets.py): geometry.icosphere.locate, level 0 from
 * the icosahedron's edge products edges (20, 3, 3) and corners (20, 3, 3); with
 * weights (n, 3) not NULL, also each direction's barycentric weights on its face's
 * corners a, b, c: d.(b x c), d.(c x a), d.(a x b) over their sum. Rows split over
 * `threads` threads (each row depends on its direction alone). */
PB_API int pb_locate_faces(const double *d, int64_t n, const double *edges, const double *corners, int64_t level,
                    int64_t *face, double *weights, int threads) {
    locate_job_t job = {d, edges, corners, level, face, weights};
    pb_parallel_ranges(n, threads, locate_range, &job);
    return 0;
}

/* flat_soup (assets.py): soup_from_triangles's kept triangles (keep
 * (m,)), their float32 corners and unit normals per corner; returns how many. */
PB_API int64_t pb_flat_soup(const double *tri, int64_t m, double area, uint8_t *keep, float *positions, float *normals) {
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    int any = 0;
    for (int64_t i = 0; i < m; i++) {
        uint8_t finite = 1;
        for (int j = 0; j < 9; j++)
            if (!isfinite((double)(float)tri[9 * i + j])) finite = 0;
        keep[i] = finite;
        if (!finite) continue;
        any = 1;
        for (int j = 0; j < 9; j++) {
            double v = (double)(float)tri[9 * i + j];
            if (v < lo[j % 3]) lo[j % 3] = v;
            if (v > hi[j % 3]) hi[j % 3] = v;
        }
    }
    if (!any) return 0;
    double dx = hi[0] - lo[0], dy = hi[1] - lo[1], dz = hi[2] - lo[2];
    double diag2 = dx * dx + dy * dy + dz * dz;
    double limit = area * (1e-30 > diag2 ? 1e-30 : diag2);
    int64_t count = 0;
    for (int64_t i = 0; i < m; i++) {
        if (!keep[i]) continue;
        double t[9];
        for (int j = 0; j < 9; j++) t[j] = (double)(float)tri[9 * i + j];
        double ux = t[3] - t[0], uy = t[4] - t[1], uz = t[5] - t[2];
        double wx = t[6] - t[0], wy = t[7] - t[1], wz = t[8] - t[2];
        double nx = uy * wz - uz * wy, ny = uz * wx - ux * wz, nz = ux * wy - uy * wx;
        double area2 = sqrt(pb_dot_xzy(nx, ny, nz, nx, ny, nz));
        if (!(area2 > limit)) {
            keep[i] = 0;
            continue;
        }
        nx = nx / area2, ny = ny / area2, nz = nz / area2;
        for (int k = 0; k < 3; k++) {
            int64_t row = 3 * count + k;
            for (int j = 0; j < 3; j++) positions[3 * row + j] = (float)tri[9 * i + 3 * k + j];
            normals[3 * row] = (float)nx, normals[3 * row + 1] = (float)ny, normals[3 * row + 2] = (float)nz;
        }
        count += 1;
    }
    return count;
}
