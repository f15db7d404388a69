/* planetbake's compiled kernels: the numba kernels of noise/_kernels.py,
 * geometry/_kernels.py, assets/_kernels.py, geometry/_hull.py and
 * geometry/icosphere.py::_split, in C, loaded through ctypes (planetbake/_native/__init__.py).
 *
 * Bit-identical to the numba kernels, which stay as the reference the tests
 * compare against: the same IEEE basic operations in the same order. Built
 * with -O2 -ffp-contract=off and without -ffast-math (build.py), so nothing is
 * reassociated or fused into a multiply-add, on x86-64 and aarch64 alike;
 * -march=native lets the compiler use this machine's vector instructions,
 * which compute every element exactly as the scalar ones do.
 *
 * Arrays arrive C-contiguous with the dtypes the Python wrappers check; face
 * indices are checked against their range there too. Every function returns
 * 0, or a negative code the wrapper turns into an exception. Parallel kernels
 * split their blocks of points over threads (pthreads); every output depends
 * on its own point only, so the results do not depend on the thread count.
 */

#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define BLOCK 256 /* points per block: the scratch arrays (17 KiB) stay in L1 */
#define MAX_THREADS 64
#define INT64_LIMIT 9.223372036854775808e18 /* 2**63 */

/* --------------------------------------------------------------- Perlin noise */

/* Perlin's gradient per hash & 15 as 2-bit fields holding g + 1 (see _packed). */
static int64_t gpack[3];

static const int GRADIENTS[16][3] = {
    {1, 1, 0},  {-1, 1, 0}, {1, -1, 0}, {-1, -1, 0}, {1, 0, 1},  {-1, 0, 1},
    {1, 0, -1}, {-1, 0, -1}, {0, 1, 1},  {0, -1, 1},  {0, 1, -1}, {0, -1, -1},
    {1, 1, 0},  {0, -1, 1}, {-1, 1, 0}, {0, -1, -1},
};

static pthread_once_t gpack_once = PTHREAD_ONCE_INIT;

static void gpack_init(void) {
    for (int axis = 0; axis < 3; axis++) {
        int64_t v = 0;
        for (int h = 0; h < 16; h++) v += (int64_t)(GRADIENTS[h][axis] + 1) << (2 * h);
        gpack[axis] = v;
    }
}

static inline __attribute__((always_inline)) int32_t cell(double f) {
    /* floor(x) wrapped to 0..255; 0 for a NaN or beyond int64 (what numpy's
     * cast gave on x86). A select, then the cast: no branch, and never a cast
     * of a value outside int64 (undefined in C). */
    double in_range = (-INT64_LIMIT <= f && f < INT64_LIMIT) ? f : 0.0;
    return (int32_t)(((int64_t)in_range) & 255);
}

static inline __attribute__((always_inline)) double fade(double t) { return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); }

static inline __attribute__((always_inline)) double lerp(double t, double a, double b) { return a + t * (b - a); }

static inline __attribute__((always_inline)) double grad(int32_t h, double x, double y, double z, const int64_t *g) {
    int s = h << 1;
    double gx = (double)(((g[0] >> s) & 3) - 1);
    double gy = (double)(((g[1] >> s) & 3) - 1);
    double gz = (double)(((g[2] >> s) & 3) - 1);
    return gx * x + gy * y + gz * z;
}

static inline __attribute__((always_inline)) double clip(double x, double lo, double hi) {
    /* as np.clip: a NaN and -0.0 pass through unchanged */
    if (x < lo) return lo;
    if (x > hi) return hi;
    return x;
}

typedef struct {
    int32_t cells[3][BLOCK];
    double frac[3][BLOCK];
    int32_t hashes[8][BLOCK];
    double values[BLOCK];
    double acc[BLOCK];
    double weight[BLOCK];
} scratch_t;

/* values[j] = noise(pts[start + j] * freq) for j < count */
static inline __attribute__((always_inline)) void noise_block(const double *restrict pts, int64_t start, int64_t count,
                               double freq, const int32_t *restrict p, scratch_t *restrict s,
                               double *restrict values) {
    const int64_t g[3] = {gpack[0], gpack[1], gpack[2]};
    int32_t *restrict cx = s->cells[0], *restrict cy = s->cells[1], *restrict cz = s->cells[2];
    double *restrict rx = s->frac[0], *restrict ry = s->frac[1], *restrict rz = s->frac[2];
    int32_t(*restrict hs)[BLOCK] = s->hashes;
    pts += 3 * start;
    for (int64_t j = 0; j < count; j++) {
        double x = pts[3 * j] * freq;
        double y = pts[3 * j + 1] * freq;
        double z = pts[3 * j + 2] * freq;
        double fx = floor(x), fy = floor(y), fz = floor(z);
        cx[j] = cell(fx);
        cy[j] = cell(fy);
        cz[j] = cell(fz);
        rx[j] = x - fx;
        ry[j] = y - fy;
        rz[j] = z - fz;
    }
    for (int64_t j = 0; j < count; j++) {
        int32_t xi = cx[j], yi = cy[j], zi = cz[j];
        int32_t a = p[xi] + yi;
        int32_t aa = p[a] + zi;
        int32_t ab = p[a + 1] + zi;
        int32_t b = p[xi + 1] + yi;
        int32_t ba = p[b] + zi;
        int32_t bb = p[b + 1] + zi;
        hs[0][j] = p[aa] & 15;
        hs[1][j] = p[ba] & 15;
        hs[2][j] = p[ab] & 15;
        hs[3][j] = p[bb] & 15;
        hs[4][j] = p[aa + 1] & 15;
        hs[5][j] = p[ba + 1] & 15;
        hs[6][j] = p[ab + 1] & 15;
        hs[7][j] = p[bb + 1] & 15;
    }
    for (int64_t j = 0; j < count; j++) {
        double x = rx[j], y = ry[j], z = rz[j];
        double u = fade(x), v = fade(y), w = fade(z);
        double x1 = x - 1.0, y1 = y - 1.0, z1 = z - 1.0;
        values[j] = lerp(w,
                         lerp(v, lerp(u, grad(hs[0][j], x, y, z, g), grad(hs[1][j], x1, y, z, g)),
                              lerp(u, grad(hs[2][j], x, y1, z, g), grad(hs[3][j], x1, y1, z, g))),
                         lerp(v, lerp(u, grad(hs[4][j], x, y, z1, g), grad(hs[5][j], x1, y, z1, g)),
                              lerp(u, grad(hs[6][j], x, y1, z1, g), grad(hs[7][j], x1, y1, z1, g))));
    }
}

enum { K_PERLIN, K_FBM, K_HETERO, K_RIDGED };

typedef struct {
    int kind;
    const double *pts;
    int64_t n;
    const int32_t *p;
    const double *freqs;
    const double *amps;
    int64_t octaves;
    double a1, a2, a3; /* fbm: norm; hetero: shift, norm; ridged: offset, gain, denom */
    double *out;
    int64_t first_block, end_block;
} noise_job_t;

static void noise_range(const noise_job_t *job) {
    scratch_t *s = malloc(sizeof(scratch_t));
    if (s == NULL) abort(); /* 31 KiB per thread */
    const double *pts = job->pts;
    const int32_t *p = job->p;
    for (int64_t k = job->first_block; k < job->end_block; k++) {
        int64_t start = k * BLOCK;
        int64_t count = job->n - start < BLOCK ? job->n - start : BLOCK;
        double *out = job->out + start;
        if (job->kind == K_PERLIN) {
            noise_block(pts, start, count, 1.0, p, s, out);
        } else if (job->kind == K_FBM) {
            double *total = s->acc;
            for (int64_t j = 0; j < count; j++) total[j] = 0.0;
            for (int64_t o = 0; o < job->octaves; o++) {
                noise_block(pts, start, count, job->freqs[o], p, s, s->values);
                double a = job->amps[o];
                for (int64_t j = 0; j < count; j++) total[j] += a * s->values[j];
            }
            for (int64_t j = 0; j < count; j++) out[j] = clip(total[j] / job->a1, -1.0, 1.0);
        } else if (job->kind == K_HETERO) {
            double *h = s->acc;
            double shift = job->a1;
            noise_block(pts, start, count, job->freqs[0], p, s, h);
            for (int64_t o = 1; o < job->octaves; o++) {
                noise_block(pts, start, count, job->freqs[o], p, s, s->values);
                double a = job->amps[o];
                for (int64_t j = 0; j < count; j++) {
                    double w = clip(h[j] + shift, 0.0, 1.0);
                    h[j] = h[j] + a * w * s->values[j];
                }
            }
            for (int64_t j = 0; j < count; j++) out[j] = clip(h[j] / job->a2, -1.0, 1.0);
        } else {
            double *result = s->acc;
            double *weight = s->weight;
            double offset = job->a1, gain = job->a2;
            for (int64_t j = 0; j < count; j++) result[j] = 0.0;
            for (int64_t o = 0; o < job->octaves; o++) {
                noise_block(pts, start, count, job->freqs[o], p, s, s->values);
                double a = job->amps[o];
                for (int64_t j = 0; j < count; j++) {
                    double signal = offset - fabs(s->values[j]);
                    signal = signal * signal;
                    if (o > 0) signal = signal * weight[j];
                    weight[j] = clip(signal * gain, 0.0, 1.0);
                    result[j] += a * signal;
                }
            }
            for (int64_t j = 0; j < count; j++)
                out[j] = clip(2.0 * result[j] / job->a3 - 1.0, -1.0, 1.0);
        }
    }
    free(s);
}

/* Calls body(ctx, first, end) over [0, n) split into `threads` contiguous
 * ranges, one per thread (this one takes the first; a thread that cannot be
 * started has its range done here). For kernels whose every output row
 * depends on its own input rows only: the bits do not depend on the split. */
typedef void (*range_fn)(void *ctx, int64_t first, int64_t end);

typedef struct {
    range_fn body;
    void *ctx;
    int64_t first, end;
} range_job_t;

static void *range_thread(void *arg) {
    range_job_t *job = (range_job_t *)arg;
    job->body(job->ctx, job->first, job->end);
    return NULL;
}

static void parallel_ranges(int64_t n, int threads, range_fn body, void *ctx) {
    if (threads > MAX_THREADS) threads = MAX_THREADS;
    if (threads > n) threads = (int)n;
    if (threads <= 1) {
        body(ctx, 0, n);
        return;
    }
    range_job_t jobs[MAX_THREADS];
    pthread_t ids[MAX_THREADS];
    int started[MAX_THREADS];
    for (int t = 0; t < threads; t++) {
        range_job_t job = {body, ctx, n * t / threads, n * (t + 1) / threads};
        jobs[t] = job;
        started[t] = t > 0 && pthread_create(&ids[t], NULL, range_thread, &jobs[t]) == 0;
    }
    body(ctx, jobs[0].first, jobs[0].end);
    for (int t = 1; t < threads; t++) {
        if (started[t])
            pthread_join(ids[t], NULL);
        else
            body(ctx, jobs[t].first, jobs[t].end);
    }
}

static void noise_blocks(void *arg, int64_t first, int64_t end) {
    noise_job_t job = *(const noise_job_t *)arg;
    job.first_block = first;
    job.end_block = end;
    noise_range(&job);
}

/* The blocks split into `threads` contiguous runs, one per thread. */
static int run_noise(noise_job_t job, int threads) {
    pthread_once(&gpack_once, gpack_init);
    parallel_ranges((job.n + BLOCK - 1) / BLOCK, threads, noise_blocks, &job);
    return 0;
}

int pb_perlin(const double *pts, int64_t n, const int32_t *p, double *out, int threads) {
    noise_job_t job = {K_PERLIN, pts, n, p, NULL, NULL, 0, 0.0, 0.0, 0.0, out, 0, 0};
    return run_noise(job, threads);
}

int pb_fbm(const double *pts, int64_t n, const int32_t *p, const double *freqs,
           const double *amps, int64_t octaves, double norm, double *out, int threads) {
    noise_job_t job = {K_FBM, pts, n, p, freqs, amps, octaves, norm, 0.0, 0.0, out, 0, 0};
    return run_noise(job, threads);
}

int pb_hetero(const double *pts, int64_t n, const int32_t *p, const double *freqs,
              const double *amps, int64_t octaves, double shift, double norm, double *out,
              int threads) {
    if (octaves < 1) return -3;
    noise_job_t job = {K_HETERO, pts, n, p, freqs, amps, octaves, shift, norm, 0.0, out, 0, 0};
    return run_noise(job, threads);
}

int pb_ridged(const double *pts, int64_t n, const int32_t *p, const double *freqs,
              const double *amps, int64_t octaves, double offset, double gain, double denom,
              double *out, int threads) {
    noise_job_t job = {K_RIDGED, pts, n, p, freqs, amps, octaves, offset, gain, denom, out, 0, 0};
    return run_noise(job, threads);
}

/* --------------------------------------------------------------- mesh normals */

/* x*x + z*z + y*y is the order numpy's einsum("ij,ij->i") sums three products
 * in on x86-64 (see geometry/_kernels.py). A zero row stays zero. */
static inline __attribute__((always_inline)) void unit(double x, double y, double z, double *ux, double *uy, double *uz) {
    double length = sqrt(x * x + z * z + y * y);
    if (length == 0.0) length = 1.0;
    *ux = x / length;
    *uy = y / length;
    *uz = z / length;
}

/* np.cross(b - a, c - a) of face i: twice its area, along its normal */
static inline __attribute__((always_inline)) void area_vector(const double *v, const int64_t *f, int64_t i, double *x, double *y,
                               double *z) {
    const double *a = v + 3 * f[3 * i], *b = v + 3 * f[3 * i + 1], *c = v + 3 * f[3 * i + 2];
    double ux = b[0] - a[0], uy = b[1] - a[1], uz = b[2] - a[2];
    double wx = c[0] - a[0], wy = c[1] - a[1], wz = c[2] - a[2];
    *x = uy * wz - uz * wy;
    *y = uz * wx - ux * wz;
    *z = ux * wy - uy * wx;
}

/* 0 when every index lies in 0..n-1, 1 when some lie in -n..-1 (wrap them,
 * as numpy's indexing does), -1 when one lies outside -n..n-1. */
int pb_index_range(const int64_t *idx, int64_t count, int64_t n) {
    int negative = 0;
    for (int64_t i = 0; i < count; i++) {
        int64_t k = idx[i];
        if (k < -n || k >= n) return -1;
        negative |= k < 0;
    }
    return negative;
}

int pb_normalize_rows(const double *v, int64_t n, double *out) {
    for (int64_t i = 0; i < n; i++)
        unit(v[3 * i], v[3 * i + 1], v[3 * i + 2], &out[3 * i], &out[3 * i + 1], &out[3 * i + 2]);
    return 0;
}

int pb_face_normals_rows(const double *v, const int64_t *f, int64_t m, double *out) {
    for (int64_t i = 0; i < m; i++) {
        double x, y, z;
        area_vector(v, f, i, &x, &y, &z);
        unit(x, y, z, &out[3 * i], &out[3 * i + 1], &out[3 * i + 2]);
    }
    return 0;
}


/* Row 3i + k of the soup: vertices[faces[i, k]], face normal i, then
 * vertex_values[faces[i, k]] (kv wide) and face_values[i] (kf wide); the faces
 * split over `threads` threads. */
#define SOUP_ROWS(NAME, T)                                                                      \
    typedef struct {                                                                            \
        const double *v, *vv, *fv;                                                              \
        const int64_t *f;                                                                       \
        int64_t kv, kf;                                                                         \
        T *positions, *normals, *values;                                                        \
    } NAME##_ctx;                                                                               \
    static void NAME##_range(void *arg, int64_t first, int64_t end) {                           \
        const NAME##_ctx *c = (const NAME##_ctx *)arg;                                          \
        const double *v = c->v, *vv = c->vv, *fv = c->fv;                                       \
        const int64_t *f = c->f;                                                                \
        int64_t kv = c->kv, kf = c->kf, width = kv + kf;                                        \
        T *positions = c->positions, *normals = c->normals, *values = c->values;                \
        for (int64_t i = first; i < end; i++) {                                                 \
            double x, y, z, nx, ny, nz;                                                         \
            area_vector(v, f, i, &x, &y, &z);                                                   \
            unit(x, y, z, &nx, &ny, &nz);                                                       \
            for (int k = 0; k < 3; k++) {                                                       \
                int64_t j = 3 * i + k, a = f[3 * i + k];                                        \
                positions[3 * j] = (T)v[3 * a];                                                 \
                positions[3 * j + 1] = (T)v[3 * a + 1];                                         \
                positions[3 * j + 2] = (T)v[3 * a + 2];                                         \
                normals[3 * j] = (T)nx;                                                         \
                normals[3 * j + 1] = (T)ny;                                                     \
                normals[3 * j + 2] = (T)nz;                                                     \
                for (int64_t q = 0; q < kv; q++) values[width * j + q] = (T)vv[kv * a + q];     \
                for (int64_t q = 0; q < kf; q++) values[width * j + kv + q] = (T)fv[kf * i + q]; \
            }                                                                                   \
        }                                                                                       \
    }                                                                                           \
    int NAME(const double *v, const int64_t *f, int64_t m, const double *vv, int64_t kv,       \
             const double *fv, int64_t kf, T *positions, T *normals, T *values, int threads) { \
        NAME##_ctx ctx = {v, vv, fv, f, kv, kf, positions, normals, values};                    \
        parallel_ranges(m, threads, NAME##_range, &ctx);                                        \
        return 0;                                                                               \
    }

SOUP_ROWS(pb_soup_rows_f64, double)
SOUP_ROWS(pb_soup_rows_f32, float)

/* sums[k, v] += the area vector of every face whose corner k is v, in face
 * order from 0.0 (each of the three sums its own array, so one pass over the
 * faces adds in the same order as three). sums is (3, n, 3). */
int pb_vertex_normal_sums(const double *v, int64_t n, const int64_t *f, int64_t m, double *sums) {
    for (int64_t i = 0; i < m; i++) {
        double x, y, z;
        area_vector(v, f, i, &x, &y, &z);
        for (int k = 0; k < 3; k++) {
            double *s = sums + 3 * (k * n + f[3 * i + k]);
            s[0] += x;
            s[1] += y;
            s[2] += z;
        }
    }
    return 0;
}

/* out[v] = unit((sums[0, v] + sums[1, v]) + sums[2, v]) with the sums above: the
 * formula of mesh.vertex_normals in one call, without its (n, 3) temporaries.
 * sums (3, n, 3) zeros from the caller (numpy's large allocations get huge
 * pages: a fraction of the page faults of a calloc here). */
int pb_vertex_normals_rows(const double *v, int64_t n, const int64_t *f, int64_t m, double *sums,
                           double *out) {
    pb_vertex_normal_sums(v, n, f, m, sums);
    const double *s0 = sums, *s1 = sums + 3 * n, *s2 = sums + 6 * n;
    for (int64_t i = 0; i < n; i++) {
        double x = (s0[3 * i] + s1[3 * i]) + s2[3 * i];
        double y = (s0[3 * i + 1] + s1[3 * i + 1]) + s2[3 * i + 1];
        double z = (s0[3 * i + 2] + s1[3 * i + 2]) + s2[3 * i + 2];
        unit(x, y, z, &out[3 * i], &out[3 * i + 1], &out[3 * i + 2]);
    }
    return 0;
}

/* --------------------------------------------------------------- icosphere split */

/* One subdivision step (geometry/icosphere.py::_split), in two calls: count
 * the edges (start (n + 1,) is filled, the edge count returned), then, with
 * the arrays of that size, split. */
int64_t pb_split_count(const int64_t *f, int64_t n_faces, int64_t n_vertices, int64_t *start) {
    memset(start, 0, sizeof(int64_t) * (size_t)(n_vertices + 1));
    for (int64_t i = 0; i < n_faces; i++)
        for (int k = 0; k < 3; k++) {
            int64_t a = f[3 * i + k], b = f[3 * i + (k + 1) % 3];
            if (a < b) start[a + 1] += 1;
        }
    for (int64_t a = 0; a < n_vertices; a++) start[a + 1] += start[a];
    return start[n_vertices];
}

int pb_split(const double *v, int64_t n_vertices, const int64_t *f, int64_t n_faces,
             const int64_t *start, int64_t *upper, double *vertices, int64_t *faces) {
    int64_t *fill = malloc(sizeof(int64_t) * (size_t)(n_vertices ? n_vertices : 1));
    if (fill == NULL) return -2;
    memcpy(fill, start, sizeof(int64_t) * (size_t)n_vertices);
    for (int64_t i = 0; i < n_faces; i++)
        for (int k = 0; k < 3; k++) {
            int64_t a = f[3 * i + k], b = f[3 * i + (k + 1) % 3];
            if (a < b) upper[fill[a]++] = b;
        }
    free(fill);
    /* each vertex's (at most six) upper neighbours in order: edges numbered (lo, hi) */
    for (int64_t a = 0; a < n_vertices; a++)
        for (int64_t e = start[a] + 1; e < start[a + 1]; e++) {
            int64_t b = upper[e], j = e - 1;
            while (j >= start[a] && upper[j] > b) {
                upper[j + 1] = upper[j];
                j -= 1;
            }
            upper[j + 1] = b;
        }
    memcpy(vertices, v, sizeof(double) * 3 * (size_t)n_vertices);
    for (int64_t a = 0; a < n_vertices; a++)
        for (int64_t e = start[a]; e < start[a + 1]; e++) {
            int64_t b = upper[e];
            double x = v[3 * a] + v[3 * b];
            double y = v[3 * a + 1] + v[3 * b + 1];
            double z = v[3 * a + 2] + v[3 * b + 2];
            double length = sqrt(x * x + z * z + y * y);
            double *out = vertices + 3 * (n_vertices + e);
            out[0] = x / length;
            out[1] = y / length;
            out[2] = z / length;
        }
    for (int64_t i = 0; i < n_faces; i++) {
        int64_t mids[3];
        for (int k = 0; k < 3; k++) {
            int64_t a = f[3 * i + k], b = f[3 * i + (k + 1) % 3];
            int64_t lo = a < b ? a : b, hi = a < b ? b : a;
            int64_t e = start[lo];
            while (e < start[lo + 1] && upper[e] != hi) e += 1;
            if (e == start[lo + 1]) return -4; /* only the high-to-low half of this edge */
            mids[k] = n_vertices + e;
        }
        int64_t a = f[3 * i], b = f[3 * i + 1], c = f[3 * i + 2];
        int64_t ab = mids[0], bc = mids[1], ca = mids[2];
        int64_t *o = faces + 12 * i;
        o[0] = a, o[1] = ab, o[2] = ca;
        o[3] = b, o[4] = bc, o[5] = ab;
        o[6] = c, o[7] = ca, o[8] = bc;
        o[9] = ab, o[10] = bc, o[11] = ca;
    }
    return 0;
}

/* --------------------------------------------------------------- assets */

#define WIDEN (1.0 + 1e-12) /* the squared pruning bound, widened against rounding */

/* x*x + z*z + y*y: numpy's einsum("ij,ij->i") on contiguous rows (see unit) */
static inline __attribute__((always_inline)) double dot_xzy(double ax, double ay, double az, double bx, double by,
                                                            double bz) {
    return ax * bx + az * bz + ay * by;
}

/* assets/_kernels.py::_triangle_distance: lod.closest_on_triangles for p and
 * triangle t of tri (m, 3, 3), fallback to the corners included. */
static inline __attribute__((always_inline)) double triangle_distance(double px, double py, double pz,
                                                                      const double *tri, int64_t t) {
    const double *v = tri + 9 * t;
    double ax = v[0], ay = v[1], az = v[2], bx = v[3], by = v[4], bz = v[5], cx = v[6], cy = v[7], cz = v[8];
    double abx = bx - ax, aby = by - ay, abz = bz - az;
    double acx = cx - ax, acy = cy - ay, acz = cz - az;
    double apx = px - ax, apy = py - ay, apz = pz - az;
    double d1 = dot_xzy(abx, aby, abz, apx, apy, apz), d2 = dot_xzy(acx, acy, acz, apx, apy, apz);
    double bpx = px - bx, bpy = py - by, bpz = pz - bz;
    double d3 = dot_xzy(abx, aby, abz, bpx, bpy, bpz), d4 = dot_xzy(acx, acy, acz, bpx, bpy, bpz);
    double cpx = px - cx, cpy = py - cy, cpz = pz - cz;
    double d5 = dot_xzy(abx, aby, abz, cpx, cpy, cpz), d6 = dot_xzy(acx, acy, acz, cpx, cpy, cpz);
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
    double d = sqrt(dot_xzy(dx, dy, dz, dx, dy, dz));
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

/* assets/_kernels.py::_cell_span: the cells of one axis [x - rad, x + rad] meets */
static inline __attribute__((always_inline)) void cell_span(double x, double rad, double lo, double size, int64_t dim,
                                                            int64_t *i0, int64_t *i1) {
    double a = floor((x - rad - lo) / size), b = floor((x + rad - lo) / size);
    double top = (double)(dim - 1);
    *i0 = 0;
    *i1 = dim - 1;
    if (a > 0) *i0 = (int64_t)(a < top ? a : top);
    if (b < top) *i1 = (int64_t)(b > 0.0 ? b : 0.0);
}

/* assets/_kernels.py::nearest_faces: the triangle nearest each point among
 * those the bounding-sphere test keeps, found through a grid of the centroids. */
int pb_nearest_faces(const double *points, int64_t n, const double *tri, const double *centroid, int64_t m,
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

/* placement.poisson_sphere's grid cell of a unit point (assets/_kernels.py::_dart_key) */
static inline __attribute__((always_inline)) int64_t dart_key(double x, double y, double z, double cell, int64_t pad,
                                                              int64_t dim) {
    int64_t c0 = (int64_t)floor((x + 1.0) / cell) + pad;
    int64_t c1 = (int64_t)floor((y + 1.0) / cell) + pad;
    int64_t c2 = (int64_t)floor((z + 1.0) / cell) + pad;
    return (c0 * dim + c1) * dim + c2;
}

/* assets/_kernels.py::throw_darts: one round of darts per active point, the
 * first free one kept; cos and sin from libm, as numpy's float64 ones. A cell
 * outside the grid is an error (-1). */
int pb_throw_darts(const double *p, int64_t t, int64_t k, const double *psi, const double *theta,
                   const int32_t *grid, int64_t cells, const int64_t *offsets, int64_t n_off, const double *pts,
                   int64_t n_pts, double r2, double cell, int64_t pad, int64_t dim, int64_t *chosen, double *picks) {
    for (int64_t i = 0; i < t; i++) {
        chosen[i] = -1;
        double px = p[3 * i], py = p[3 * i + 1], pz = p[3 * i + 2];
        /* e1 = branching.perpendicular(p): unit(helper x p); e2 = p x e1 */
        double hx = fabs(px) < 0.9 ? 1.0 : 0.0, hy = 0.0, hz = fabs(px) < 0.9 ? 0.0 : 1.0;
        double ax, ay, az;
        unit(hy * pz - hz * py, hz * px - hx * pz, hx * py - hy * px, &ax, &ay, &az);
        double bx = py * az - pz * ay, by = pz * ax - px * az, bz = px * ay - py * ax;
        for (int64_t j = 0; j < k; j++) {
            double cp = cos(psi[i * k + j]), sp = sin(psi[i * k + j]);
            double ct = cos(theta[i * k + j]), st = sin(theta[i * k + j]);
            double qx = ct * px + st * (cp * ax + sp * bx);
            double qy = ct * py + st * (cp * ay + sp * by);
            double qz = ct * pz + st * (cp * az + sp * bz);
            unit(qx, qy, qz, &qx, &qy, &qz);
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

/* assets/_kernels.py::admit_darts: the darts q (m, 3) added to pts (capacity
 * rows) from row count and to the grid; returns how many, or -1 (a cell
 * outside the grid, no room). keys (m,), fresh (m,) are scratch. */
int64_t pb_admit_darts(const double *q, int64_t m, int32_t *grid, int64_t cells, const int64_t *offsets,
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

/* geometry/icosphere.py::_unit_sum of one row (assets/_kernels.py::_unit_sum) */
static inline __attribute__((always_inline)) void unit_sum(const double *a, const double *b, double *out) {
    double x = a[0] + b[0], y = a[1] + b[1], z = a[2] + b[2];
    double length = sqrt(x * x + z * z + y * y);
    out[0] = x / length, out[1] = y / length, out[2] = z / length;
}

/* geometry/icosphere.py::_side of one row: d . (p x q) */
static inline __attribute__((always_inline)) double side(const double *d, const double *p, const double *q) {
    return dot_xzy(d[0], d[1], d[2], p[1] * q[2] - p[2] * q[1], p[2] * q[0] - p[0] * q[2], p[0] * q[1] - p[1] * q[0]);
}

/* assets/_kernels.py::locate_faces: geometry.icosphere.locate, level 0 from
 * the icosahedron's edge products edges (20, 3, 3) and corners (20, 3, 3). */
int pb_locate_faces(const double *d, int64_t n, const double *edges, const double *corners, int64_t level,
                    int64_t *face) {
    for (int64_t i = 0; i < n; i++) {
        const double *di = d + 3 * i;
        int64_t f = 0;
        double top = 0.0;
        for (int64_t g = 0; g < 20; g++) {
            const double *e = edges + 9 * g;
            double low = dot_xzy(di[0], di[1], di[2], e[0], e[1], e[2]);
            for (int k = 1; k < 3; k++) {
                double v = dot_xzy(di[0], di[1], di[2], e[3 * k], e[3 * k + 1], e[3 * k + 2]);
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
    }
    return 0;
}

/* assets/_kernels.py::flat_soup: soup_from_triangles's kept triangles (keep
 * (m,)), their float32 corners and unit normals per corner; returns how many. */
int64_t pb_flat_soup(const double *tri, int64_t m, double area, uint8_t *keep, float *positions, float *normals) {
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
        double area2 = sqrt(dot_xzy(nx, ny, nz, nx, ny, nz));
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

/* --------------------------------------------------------------- collider hulls */

/* max(acc, v) and min(acc, v) as Python's (and numba's) builtins: v only when it
 * compares greater (less), so a NaN or an equal v keeps acc. */
static inline __attribute__((always_inline)) double py_max(double acc, double v) { return v > acc ? v : acc; }

static inline __attribute__((always_inline)) double py_min(double acc, double v) { return v < acc ? v : acc; }
static inline int64_t py_min_i64(int64_t a, int64_t b) { return a < b ? a : b; }

/* geometry/_hull.py::_plane: unit normal and offset of the plane through p[a],
 * p[b], p[c] (counter-clockwise) into pl[0..3]. */
static inline __attribute__((always_inline)) void hull_plane(const double *p, int64_t a, int64_t b, int64_t c,
                                                             double *pl) {
    const double *pa = p + 3 * a, *pb = p + 3 * b, *pc = p + 3 * c;
    double ux = pb[0] - pa[0], uy = pb[1] - pa[1], uz = pb[2] - pa[2];
    double wx = pc[0] - pa[0], wy = pc[1] - pa[1], wz = pc[2] - pa[2];
    double nx = uy * wz - uz * wy, ny = uz * wx - ux * wz, nz = ux * wy - uy * wx;
    double length = sqrt(nx * nx + ny * ny + nz * nz);
    if (length == 0.0) length = 1.0;
    nx = nx / length;
    ny = ny / length;
    nz = nz / length;
    pl[0] = nx;
    pl[1] = ny;
    pl[2] = nz;
    pl[3] = nx * pa[0] + ny * pa[1] + nz * pa[2];
}

/* planes[f] . p[i] - offset: point i's height above face f's plane */
static inline __attribute__((always_inline)) double hull_height(const double *planes, int64_t f, const double *p,
                                                                int64_t i) {
    const double *pl = planes + 4 * f, *q = p + 3 * i;
    double d = pl[0] * q[0] + pl[1] * q[1] + pl[2] * q[2];
    return d - pl[3];
}

/* Does face g hold edge (b, a), the twin of face f's edge (a, b)? */
static inline __attribute__((always_inline)) int hull_twin(const int64_t *faces, int64_t g, int64_t a, int64_t b) {
    const int64_t *fg = faces + 3 * g;
    return (fg[0] == b && fg[1] == a) || (fg[1] == b && fg[2] == a) || (fg[2] == b && fg[0] == a);
}

/* geometry/_hull.py::hull_faces: the convex hull's faces of p (n, 3), outward
 * and counter-clockwise, written to the prefix of faces (capacity, 3), which is
 * also the kernel's face list while it runs; the number of faces returned, 0
 * when the points span no volume or the capacity ran out (the caller retries
 * with more). -1 where numba's bounds check raises (a capacity below the first
 * tetrahedron's four faces, a horizon longer than the capacity), -2 out of
 * memory, -3 a negative capacity (numpy's "negative dimensions"). */
int64_t pb_hull_faces(const double *p, int64_t n, double eps, int64_t capacity, int64_t *faces) {
    if (n < 4) return 0;
    /* The first tetrahedron: the extremes in x, the point farthest from their
     * line, the point farthest from their plane. */
    int64_t i0 = 0;
    for (int64_t i = 0; i < n; i++)
        if (p[3 * i] < p[3 * i0]) i0 = i;
    int64_t i1 = i0;
    double best = -1.0;
    for (int64_t i = 0; i < n; i++) {
        double dx = p[3 * i] - p[3 * i0], dy = p[3 * i + 1] - p[3 * i0 + 1], dz = p[3 * i + 2] - p[3 * i0 + 2];
        double d = dx * dx + dy * dy + dz * dz;
        if (d > best) i1 = i, best = d;
    }
    if (best <= eps * eps) return 0;
    double ex = p[3 * i1] - p[3 * i0], ey = p[3 * i1 + 1] - p[3 * i0 + 1], ez = p[3 * i1 + 2] - p[3 * i0 + 2];
    int64_t i2 = i0;
    best = -1.0;
    for (int64_t i = 0; i < n; i++) {
        double vx = p[3 * i] - p[3 * i0], vy = p[3 * i + 1] - p[3 * i0 + 1], vz = p[3 * i + 2] - p[3 * i0 + 2];
        double cx = vy * ez - vz * ey, cy = vz * ex - vx * ez, cz = vx * ey - vy * ex;
        double d = cx * cx + cy * cy + cz * cz;
        if (d > best) i2 = i, best = d;
    }
    if (best <= (eps * eps) * (ex * ex + ey * ey + ez * ez)) return 0;
    double base[4];
    hull_plane(p, i0, i1, i2, base);
    int64_t i3 = i0;
    best = -1.0;
    for (int64_t i = 0; i < n; i++) {
        double d = fabs(base[0] * p[3 * i] + base[1] * p[3 * i + 1] + base[2] * p[3 * i + 2] - base[3]);
        if (d > best) i3 = i, best = d;
    }
    if (best <= eps) return 0;
    if (capacity < 0) return -3;
    if (capacity < 4) return -1;

    /* planes (capacity, 4), visible, cand (capacity,), horizon (capacity, 2),
     * dist (n,), owner (n,), alive, reached (capacity,): one block. */
    size_t cap = (size_t)capacity, un = (size_t)n;
    char *block = calloc(1, sizeof(double) * (4 * cap + un) + sizeof(int64_t) * (4 * cap + un) + 2 * cap);
    if (block == NULL) return -2;
    double *planes = (double *)block;
    double *dist = planes + 4 * cap;
    int64_t *visible = (int64_t *)(dist + un);
    int64_t *cand = visible + cap;
    int64_t *horizon = cand + cap;
    int64_t *owner = horizon + 2 * cap;
    uint8_t *alive = (uint8_t *)(owner + un);
    uint8_t *reached = alive + cap;

    int64_t count = 0;
    if (base[0] * p[3 * i3] + base[1] * p[3 * i3 + 1] + base[2] * p[3 * i3 + 2] - base[3] > 0) {
        int64_t t = i1; /* i3 must lie behind face (i0, i1, i2) */
        i1 = i2;
        i2 = t;
    }
    const int64_t first[4][3] = {{i0, i1, i2}, {i0, i3, i1}, {i1, i3, i2}, {i2, i3, i0}};
    for (int k = 0; k < 4; k++) {
        faces[3 * count] = first[k][0];
        faces[3 * count + 1] = first[k][1];
        faces[3 * count + 2] = first[k][2];
        hull_plane(p, first[k][0], first[k][1], first[k][2], planes + 4 * count);
        alive[count] = 1;
        count += 1;
    }

    /* owner[i]: a face point i lies outside of, -1 once it is inside or a hull vertex. */
    for (int64_t i = 0; i < n; i++) {
        owner[i] = -1;
        for (int64_t f = 0; f < count; f++) {
            double d = hull_height(planes, f, p, i);
            if (d > eps && d > dist[i]) owner[i] = f, dist[i] = d;
        }
    }
    owner[i0] = owner[i1] = owner[i2] = owner[i3] = -1;

    int64_t status = 0;
    for (;;) {
        int64_t far = -1;
        best = 0.0;
        for (int64_t i = 0; i < n; i++)
            if (owner[i] >= 0 && dist[i] > best) far = i, best = dist[i];
        if (far < 0) break;
        int64_t nvis = 0;
        for (int64_t f = 0; f < count; f++)
            /* Faces far lies on (within eps) go too: coning their edges to it
             * would make faces of no area, whose planes see nothing. */
            if (alive[f] && hull_height(planes, f, p, far) > -eps) visible[nvis++] = f;
        /* Keep the seen faces edge-connected to the face that holds far: where
         * rounding splits the faces far is (nearly) coplanar with, one region. */
        int64_t seed = owner[far];
        memcpy(cand, visible, sizeof(int64_t) * (size_t)nvis);
        memset(reached, 0, (size_t)nvis);
        for (int64_t j = 0; j < nvis; j++)
            if (cand[j] == seed) {
                reached[j] = 1;
                visible[0] = seed;
            }
        int64_t kept = 1, head = 0;
        while (head < kept) {
            int64_t f = visible[head++];
            for (int64_t j = 0; j < nvis; j++) {
                if (reached[j]) continue;
                int64_t g = cand[j];
                int shared = 0;
                for (int k = 0; k < 3 && !shared; k++)
                    shared = hull_twin(faces, g, faces[3 * f + k], faces[3 * f + (k + 1) % 3]);
                if (shared) {
                    reached[j] = 1;
                    visible[kept++] = g;
                }
            }
        }
        nvis = kept;
        /* The horizon: edges of seen faces whose twin belongs to an unseen face. */
        int64_t nh = 0;
        for (int64_t j = 0; j < nvis; j++) {
            int64_t f = visible[j];
            for (int k = 0; k < 3; k++) {
                int64_t a = faces[3 * f + k], b = faces[3 * f + (k + 1) % 3];
                int twin_seen = 0;
                for (int64_t jj = 0; jj < nvis && !twin_seen; jj++) twin_seen = hull_twin(faces, visible[jj], a, b);
                if (!twin_seen) {
                    if (nh >= capacity) {
                        status = -1;
                        goto done;
                    }
                    horizon[2 * nh] = a;
                    horizon[2 * nh + 1] = b;
                    nh += 1;
                }
            }
        }
        if (count + nh > capacity) goto done; /* status 0: retried with more */
        for (int64_t j = 0; j < nvis; j++) alive[visible[j]] = 0;
        for (int64_t h = 0; h < nh; h++) {
            int64_t a = horizon[2 * h], b = horizon[2 * h + 1];
            faces[3 * count] = a;
            faces[3 * count + 1] = b;
            faces[3 * count + 2] = far;
            hull_plane(p, a, b, far, planes + 4 * count);
            alive[count] = 1;
            count += 1;
        }
        owner[far] = -1;
        /* The points the removed faces held go to a face they are outside of, or
         * in (every live face is asked, not only the new ones: rounding may leave
         * a point outside an old face next to the new ones). */
        for (int64_t i = 0; i < n; i++) {
            int64_t f = owner[i];
            if (f >= 0 && !alive[f]) {
                owner[i] = -1;
                dist[i] = 0.0;
                for (int64_t g = 0; g < count; g++) {
                    if (!alive[g]) continue;
                    double d = hull_height(planes, g, p, i);
                    if (d > eps && d > dist[i]) owner[i] = g, dist[i] = d;
                }
            }
        }
    }
    for (int64_t f = 0; f < count; f++)
        if (alive[f]) {
            faces[3 * status] = faces[3 * f];
            faces[3 * status + 1] = faces[3 * f + 1];
            faces[3 * status + 2] = faces[3 * f + 2];
            status += 1;
        }
done:
    free(block);
    return status;
}

/* geometry/_hull.py::_segment_point: squared distance from p to segment ab. */
static inline __attribute__((always_inline)) double segment_d2(double px, double py, double pz, const double *a,
                                                               const double *b) {
    double ux = b[0] - a[0], uy = b[1] - a[1], uz = b[2] - a[2];
    double wx = px - a[0], wy = py - a[1], wz = pz - a[2];
    double uu = ux * ux + uy * uy + uz * uz;
    double t = uu == 0.0 ? 0.0 : (wx * ux + wy * uy + wz * uz) / uu;
    t = py_min(1.0, py_max(0.0, t));
    double dx = wx - t * ux, dy = wy - t * uy, dz = wz - t * uz;
    return dx * dx + dy * dy + dz * dz;
}

/* geometry/_hull.py::_triangle_d2: squared distance from p to triangle t (3, 3):
 * inside its prism the distance to its plane, else to its nearest edge. */
static inline __attribute__((always_inline)) double triangle_d2(double px, double py, double pz, const double *t) {
    const double *a = t, *b = t + 3, *c = t + 6;
    double ax = a[0], ay = a[1], az = a[2];
    double bx = b[0], by = b[1], bz = b[2];
    double cx = c[0], cy = c[1], cz = c[2];
    double ux = bx - ax, uy = by - ay, uz = bz - az;
    double vx = cx - ax, vy = cy - ay, vz = cz - az;
    double nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx;
    double nn = nx * nx + ny * ny + nz * nz;
    double wx = px - ax, wy = py - ay, wz = pz - az;
    if (nn > 0.0) {
        /* Barycentric sides: p projects inside when it is left of every edge. */
        double s0 = nx * (uy * wz - uz * wy) + ny * (uz * wx - ux * wz) + nz * (ux * wy - uy * wx);
        double qx = px - bx, qy = py - by, qz = pz - bz;
        double ex = cx - bx, ey = cy - by, ez = cz - bz;
        double s1 = nx * (ey * qz - ez * qy) + ny * (ez * qx - ex * qz) + nz * (ex * qy - ey * qx);
        double rx = px - cx, ry = py - cy, rz = pz - cz;
        double gx = ax - cx, gy = ay - cy, gz = az - cz;
        double s2 = nx * (gy * rz - gz * ry) + ny * (gz * rx - gx * rz) + nz * (gx * ry - gy * rx);
        if (s0 >= 0.0 && s1 >= 0.0 && s2 >= 0.0) {
            double h = nx * wx + ny * wy + nz * wz;
            return h * h / nn;
        }
    }
    return py_min(py_min(segment_d2(px, py, pz, a, b), segment_d2(px, py, pz, b, c)), segment_d2(px, py, pz, c, a));
}

/* geometry/_hull.py::nearest_distances: out[i] = the distance from points[i]
 * (n, 3) to the nearest of the triangles tri (m, 3, 3). Each triangle has a
 * bounding sphere (centroid, farthest corner), each run of GROUP triangles one
 * around theirs; a group, then a triangle, is skipped when its sphere cannot
 * hold a point nearer than the best so far, which starts at the triangle whose
 * sphere is nearest within the group whose sphere is nearest. The points split
 * over `threads` threads (each out[i] depends on points[i] only). -1 for points
 * and no triangle (numba's bounds check), -2 out of memory. */
#define GROUP 16

typedef struct {
    const double *points, *tri, *centre, *reach, *gcentre, *greach;
    int64_t m, groups;
    double *out;
    double *gbound; /* scratch: `groups` doubles per thread */
} nearest_ctx;

static void nearest_range(const nearest_ctx *c, int64_t first_point, int64_t end_point, double *gbound) {
    const double *tri = c->tri, *centre = c->centre, *reach = c->reach;
    const double *gcentre = c->gcentre, *greach = c->greach;
    int64_t m = c->m, groups = c->groups;
    for (int64_t i = first_point; i < end_point; i++) {
        double px = c->points[3 * i], py = c->points[3 * i + 1], pz = c->points[3 * i + 2];
        int64_t near = 0;
        double low = INFINITY;
        for (int64_t g = 0; g < groups; g++) {
            double dx = px - gcentre[3 * g], dy = py - gcentre[3 * g + 1], dz = pz - gcentre[3 * g + 2];
            gbound[g] = sqrt(dx * dx + dy * dy + dz * dz) - greach[g];
            if (gbound[g] < low) near = g, low = gbound[g];
        }
        int64_t first = near * GROUP, hi = py_min_i64(m, (near + 1) * GROUP);
        low = INFINITY;
        for (int64_t f = near * GROUP; f < hi; f++) {
            double dx = px - centre[3 * f], dy = py - centre[3 * f + 1], dz = pz - centre[3 * f + 2];
            double bound = sqrt(dx * dx + dy * dy + dz * dz) - reach[f];
            if (bound < low) first = f, low = bound;
        }
        double best = triangle_d2(px, py, pz, tri + 9 * first);
        for (int64_t g = 0; g < groups; g++) {
            if (gbound[g] > 0.0 && gbound[g] * gbound[g] >= best) continue;
            int64_t end = py_min_i64(m, (g + 1) * GROUP);
            for (int64_t f = g * GROUP; f < end; f++) {
                double dx = px - centre[3 * f], dy = py - centre[3 * f + 1], dz = pz - centre[3 * f + 2];
                double bound = sqrt(dx * dx + dy * dy + dz * dz) - reach[f];
                if (bound > 0.0 && bound * bound >= best) continue;
                double d2 = triangle_d2(px, py, pz, tri + 9 * f);
                if (d2 < best) best = d2;
            }
        }
        c->out[i] = sqrt(best);
    }
}

static void nearest_points(void *arg, int64_t first, int64_t end) {
    const nearest_ctx *c = (const nearest_ctx *)arg;
    double *gbound = malloc(sizeof(double) * (size_t)(c->groups > 0 ? c->groups : 1));
    if (gbound == NULL) abort(); /* a few KiB per thread */
    nearest_range(c, first, end, gbound);
    free(gbound);
}

int pb_nearest_distances(const double *points, int64_t n, const double *tri, int64_t m, double *out,
                         int threads) {
    if (n == 0) return 0;
    if (m == 0) return -1;
    int64_t groups = (m + GROUP - 1) / GROUP;
    double *centre = malloc(sizeof(double) * (4 * (size_t)m + 4 * (size_t)groups));
    if (centre == NULL) return -2;
    double *reach = centre + 3 * m, *gcentre = reach + m, *greach = gcentre + 3 * groups;
    for (int64_t f = 0; f < m; f++) {
        const double *t = tri + 9 * f;
        double *c = centre + 3 * f;
        for (int j = 0; j < 3; j++) c[j] = (t[j] + t[3 + j] + t[6 + j]) / 3.0;
        double r = 0.0;
        for (int k = 0; k < 3; k++) {
            double dx = t[3 * k] - c[0], dy = t[3 * k + 1] - c[1], dz = t[3 * k + 2] - c[2];
            r = py_max(r, sqrt(dx * dx + dy * dy + dz * dz));
        }
        reach[f] = r;
    }
    for (int64_t g = 0; g < groups; g++) {
        int64_t lo = g * GROUP, hi = py_min_i64(m, (g + 1) * GROUP);
        for (int j = 0; j < 3; j++) {
            double acc = 0.0;
            for (int64_t f = lo; f < hi; f++) acc += centre[3 * f + j];
            gcentre[3 * g + j] = acc / (double)(hi - lo);
        }
        double r = 0.0;
        for (int64_t f = lo; f < hi; f++) {
            double dx = centre[3 * f] - gcentre[3 * g], dy = centre[3 * f + 1] - gcentre[3 * g + 1];
            double dz = centre[3 * f + 2] - gcentre[3 * g + 2];
            r = py_max(r, sqrt(dx * dx + dy * dy + dz * dz) + reach[f]);
        }
        greach[g] = r;
    }
    nearest_ctx ctx = {points, tri, centre, reach, gcentre, greach, m, groups, out, NULL};
    parallel_ranges(n, threads, nearest_points, &ctx);
    free(centre);
    return 0;
}

/* geometry/_hull.py::radial_gap_max: the largest |r_render - r_proxy| along
 * the rays from the centre through the render LOD0's samples: every vertex
 * (unit (V, 3) times altitude (V,), rounded to float32 as the files hold it)
 * and every face centre (faces (F, 3)). A sample on face f meets the planes of
 * group[f] (normals (G, W, 3), offsets (G, W); a plane counts where it faces
 * the ray and lies ahead of the centre, else its t is inf); the proxy's radius
 * is the least t. A vertex takes the last face that holds it (numpy's
 * assignment order). -1 for an index out of range, -2 out of memory. */
int pb_radial_gap_max(const double *unit, const double *altitude, int64_t nv, const int64_t *faces,
                      int64_t nf, const int64_t *group, const double *normals, const double *offsets,
                      int64_t ng, int64_t width, double *out) {
    int64_t *owner = malloc(sizeof(int64_t) * (size_t)(nv > 0 ? nv : 1));
    /* float, as the files hold them: GCC 12's vectorizer at -O3 drops a
     * (double)(float) round trip in registers; a float array keeps the rounding. */
    float *corners = malloc(sizeof(float) * 3 * (size_t)(nv > 0 ? nv : 1));
    if (owner == NULL || corners == NULL) {
        free(owner);
        free(corners);
        return -2;
    }
    for (int64_t v = 0; v < nv; v++) {
        owner[v] = -1;
        for (int j = 0; j < 3; j++) corners[3 * v + j] = (float)(unit[3 * v + j] * altitude[v]);
    }
    int status = 0;
    for (int64_t f = 0; f < nf && status == 0; f++) {
        if (group[f] < 0 || group[f] >= ng) status = -1;
        for (int k = 0; k < 3; k++) {
            int64_t v = faces[3 * f + k];
            if (v < 0 || v >= nv) status = -1;
            else owner[v] = f;
        }
    }
    double best = -INFINITY;
    for (int64_t s = 0; s < nv + nf && status == 0; s++) {
        double px, py, pz;
        int64_t g;
        if (s < nv) {
            if (owner[s] < 0) continue; /* no face holds it: not on the surface */
            px = (double)corners[3 * s], py = (double)corners[3 * s + 1], pz = (double)corners[3 * s + 2];
            g = group[owner[s]];
        } else {
            const int64_t *t = faces + 3 * (s - nv);
            const float *a = corners + 3 * t[0], *b = corners + 3 * t[1], *c = corners + 3 * t[2];
            px = ((double)a[0] + (double)b[0] + (double)c[0]) / 3.0;
            py = ((double)a[1] + (double)b[1] + (double)c[1]) / 3.0;
            pz = ((double)a[2] + (double)b[2] + (double)c[2]) / 3.0;
            g = group[s - nv];
        }
        double r = sqrt(px * px + py * py + pz * pz);
        double dx = px / r, dy = py / r, dz = pz / r;
        double t = INFINITY;
        for (int64_t w = 0; w < width; w++) {
            const double *n = normals + 3 * (g * width + w);
            double h = offsets[g * width + w];
            double facing = n[0] * dx + n[1] * dy + n[2] * dz;
            double tw = (facing > 0.0 && h > 0.0) ? h / facing : INFINITY;
            t = py_min(t, tw);
        }
        double gap = fabs(t - r);
        if (gap != gap) best = gap; /* NaN stays, as numpy's max */
        else if (best == best && gap > best) best = gap;
    }
    free(owner);
    free(corners);
    *out = best;
    return status;
}

/* geometry/_hull.py::plane_gaps: out[i] = |min over the planes f of (offsets[f] -
 * normals[f] . points[i])| + slack[i]: how far each point (n, 3) of a mesh inside
 * a convex hull lies from the hull's boundary (planes (m, 3) unit normals,
 * offsets (m,)), plus its grid slack. The dot product summed x, y, z in order.
 * -1 for points and no plane (numba's bounds check). */
int pb_plane_gaps(const double *points, const double *slack, int64_t n, const double *normals,
                  const double *offsets, int64_t m, double *out) {
    if (n == 0) return 0;
    if (m == 0) return -1;
    for (int64_t i = 0; i < n; i++) {
        double px = points[3 * i], py = points[3 * i + 1], pz = points[3 * i + 2];
        double low = INFINITY;
        for (int64_t f = 0; f < m; f++) {
            const double *q = normals + 3 * f;
            double v = offsets[f] - (q[0] * px + q[1] * py + q[2] * pz);
            if (v < low || v != v) low = v;
        }
        out[i] = fabs(low) + slack[i];
    }
    return 0;
}

/* --------------------------------------------------------------- palette */

/* terrain/_kernels.py::palette_rows: row i of (m, 3) out is the colour table
 * at t = clip((altitude[i] - low) / (high - low), 0, 1): numpy.interp(t, xs,
 * ys[:, c]) for each channel c, with numpy's bits (arr_interp in numpy's
 * compiled_base.c): a NaN t stays NaN; the knot j is the last with xs[j] <= t
 * (-1 below the first knot, p above the last); below or above, the end
 * values; on the last knot or exactly on knot j, ys[j]; otherwise
 * slope * (t - xs[j]) + ys[j], slope = (ys[j+1] - ys[j]) / (xs[j+1] - xs[j]),
 * then from the right knot if that is NaN, then ys[j] if that is NaN too and
 * the knots' values are equal. xs (p,) nondecreasing, p >= 2; ys (p, 3). */
typedef struct {
    const double *altitude, *xs, *ys;
    double low, span;
    int64_t p;
    double *out;
} palette_job_t;

static void palette_range(void *arg, int64_t first, int64_t end) {
    const palette_job_t *job = (const palette_job_t *)arg;
    const double *xs = job->xs, *ys = job->ys;
    const int64_t p = job->p;
    for (int64_t i = first; i < end; i++) {
        double t = (job->altitude[i] - job->low) / job->span;
        double *o = job->out + 3 * i;
        if (t != t) {
            o[0] = o[1] = o[2] = t;
            continue;
        }
        t = t > 0.0 ? t : 0.0; /* numpy's clip: max, then min, NaN kept above */
        t = t < 1.0 ? t : 1.0;
        int64_t j;
        if (t > xs[p - 1]) j = p;
        else if (t < xs[0]) j = -1;
        else {
            int64_t lo = 0, hi = p; /* the first knot above t, less one */
            while (lo < hi) {
                int64_t mid = lo + ((hi - lo) >> 1);
                if (t >= xs[mid]) lo = mid + 1;
                else hi = mid;
            }
            j = lo - 1;
        }
        for (int c = 0; c < 3; c++) {
            double v;
            if (j == -1) v = ys[c];
            else if (j == p) v = ys[3 * (p - 1) + c];
            else if (j == p - 1 || xs[j] == t) v = ys[3 * j + c];
            else {
                double y0 = ys[3 * j + c], y1 = ys[3 * (j + 1) + c];
                double slope = (y1 - y0) / (xs[j + 1] - xs[j]);
                v = slope * (t - xs[j]) + y0;
                if (v != v) {
                    v = slope * (t - xs[j + 1]) + y1;
                    if (v != v && y0 == y1) v = y0;
                }
            }
            o[c] = v;
        }
    }
}

/* Rows split over `threads` threads (each row depends on its altitude alone). */
int pb_palette_rows(const double *altitude, int64_t m, double low, double high, const double *xs,
                    const double *ys, int64_t p, double *out, int threads) {
    if (p < 2) return -1;
    palette_job_t job = {altitude, xs, ys, low, high - low, p, out};
    parallel_ranges(m, threads, palette_range, &job);
    return 0;
}

/* --------------------------------------------------------------- per-face rows */

/* geometry/_kernels.py::face_rows: whether each face's three corner rows of
 * corners (3m, k) float32 are equal (compared as numbers: NaN never equal,
 * -0.0 equal to 0.0, as numpy's ==), filling out (m, k) with corner 0's row as
 * it goes; 1 when all agree, 0 at the first face whose corners differ. */
int pb_face_rows_f32(const float *corners, int64_t m, int64_t k, float *out) {
    for (int64_t i = 0; i < m; i++) {
        const float *a = corners + 3 * k * i, *b = a + k, *c = b + k;
        for (int64_t j = 0; j < k; j++) {
            if (!(a[j] == b[j] && a[j] == c[j])) return 0;
            out[k * i + j] = a[j];
        }
    }
    return 1;
}

/* --------------------------------------------------------------- distinct rows */

/* A distinct row in the table below: its keys inline (at most RANK_MAX_K) and its group. */
#define RANK_MAX_K 4
typedef struct {
    uint32_t key[RANK_MAX_K];
    int64_t group; /* -1: empty slot */
} rank_slot_t;

static uint64_t row_hash(const uint32_t *row, int64_t k) {
    uint64_t h = 0x9E3779B97F4A7C15ull;
    for (int64_t j = 0; j < k; j++) h = (h ^ row[j]) * 0x100000001B3ull;
    return h ^ (h >> 29);
}

static int keys_less(const uint32_t *x, const uint32_t *y, int64_t k) {
    for (int64_t j = 0; j < k; j++)
        if (x[j] != y[j]) return x[j] < y[j];
    return 0;
}

/* geometry/mesh.py::unique_rows' ranks: bits (n, k) uint32, the bits of float32
 * rows with no NaN and no -0.0, k <= 4 (each float's bits become an unsigned
 * key in the floats' order: sign bit flipped for positives, every bit for
 * negatives); rank (n,) out: each row's
 * index among the distinct rows sorted lexicographically; first (n,) out:
 * first[r] a row of rank r, for r below the count of distinct rows, which is
 * returned (-2: no memory, -1: k too wide). The distinct rows are found with a
 * hash table that holds their keys and grows with them (about twice the
 * distinct rows, not the rows: it stays in cache), then sorted as records of
 * their own; the table's order never shows, so neither does the hash. */
int64_t pb_rank_rows(const uint32_t *bits, int64_t n, int64_t k, int64_t *rank, int64_t *first) {
    if (k < 1 || k > RANK_MAX_K) return -1;
    int64_t size = 1024, d = 0;
    rank_slot_t *table = malloc(sizeof(rank_slot_t) * (size_t)size);
    int64_t *row_of = malloc(sizeof(int64_t) * (size_t)(n ? n : 1));
    if (!table || !row_of) {
        free(table), free(row_of);
        return -2;
    }
    for (int64_t s = 0; s < size; s++) table[s].group = -1;
    for (int64_t i = 0; i < n; i++) {
        uint32_t row[RANK_MAX_K];
        for (int64_t j = 0; j < k; j++) { /* the float's bits as a key in its order */
            uint32_t b = bits[k * i + j];
            row[j] = (b & 0x80000000u) ? ~b : (b | 0x80000000u);
        }
        if (2 * (d + 1) > size) { /* grow: the distinct rows so far, rehashed */
            int64_t bigger = 2 * size;
            rank_slot_t *grown = malloc(sizeof(rank_slot_t) * (size_t)bigger);
            if (!grown) {
                free(table), free(row_of);
                return -2;
            }
            for (int64_t s = 0; s < bigger; s++) grown[s].group = -1;
            for (int64_t s = 0; s < size; s++) {
                if (table[s].group < 0) continue;
                int64_t t = (int64_t)(row_hash(table[s].key, k) & (uint64_t)(bigger - 1));
                while (grown[t].group >= 0) t = (t + 1) & (bigger - 1);
                grown[t] = table[s];
            }
            free(table);
            table = grown;
            size = bigger;
        }
        int64_t s = (int64_t)(row_hash(row, k) & (uint64_t)(size - 1));
        for (;;) {
            rank_slot_t *slot = &table[s];
            if (slot->group < 0) {
                memcpy(slot->key, row, sizeof(uint32_t) * (size_t)k);
                slot->group = d;
                row_of[d] = i;
                rank[i] = d++;
                break;
            }
            if (memcmp(slot->key, row, sizeof(uint32_t) * (size_t)k) == 0) {
                rank[i] = slot->group;
                break;
            }
            s = (s + 1) & (size - 1);
        }
    }
    /* the distinct rows as records (keys, group), merge-sorted by their keys */
    rank_slot_t *rec = malloc(sizeof(rank_slot_t) * (size_t)(d ? d : 1));
    rank_slot_t *spare = malloc(sizeof(rank_slot_t) * (size_t)(d ? d : 1));
    int64_t *rank_of = malloc(sizeof(int64_t) * (size_t)(d ? d : 1));
    if (!rec || !spare || !rank_of) {
        free(table), free(row_of), free(rec), free(spare), free(rank_of);
        return -2;
    }
    int64_t m = 0;
    for (int64_t s = 0; s < size; s++)
        if (table[s].group >= 0) rec[m++] = table[s];
    free(table);
    for (int64_t width = 1; width < d; width *= 2) {
        for (int64_t lo = 0; lo < d; lo += 2 * width) {
            int64_t mid = lo + width < d ? lo + width : d;
            int64_t hi = lo + 2 * width < d ? lo + 2 * width : d;
            int64_t a = lo, b = mid, o = lo;
            while (a < mid && b < hi)
                spare[o++] = keys_less(rec[b].key, rec[a].key, k) ? rec[b++] : rec[a++];
            while (a < mid) spare[o++] = rec[a++];
            while (b < hi) spare[o++] = rec[b++];
        }
        rank_slot_t *t = rec;
        rec = spare;
        spare = t;
    }
    for (int64_t r = 0; r < d; r++) {
        rank_of[rec[r].group] = r;
        first[r] = row_of[rec[r].group];
    }
    for (int64_t i = 0; i < n; i++) rank[i] = rank_of[rank[i]];
    free(row_of), free(rec), free(spare), free(rank_of);
    return d;
}
