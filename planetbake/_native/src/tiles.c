/* Tile kernels (geometry/tiles.py): the Goldberg dual of a closed triangle mesh,
 * each vertex's ring of faces counter-clockwise and its neighbours in edge order. */
#include "pb.h"

/* pb_tile_rings (tiles.py): for faces (m, 3) int64, counter-clockwise seen from
 * outside, of a closed oriented 2-manifold on nv vertices, the dual's rings:
 * offsets (nv + 1) int64, vertex v's ring being ring[offsets[v] .. offsets[v + 1]),
 * 3m entries in all.
 *
 * ring[k] is the k-th face around v counter-clockwise seen from outside;
 * nbr[k] the neighbour across the dual edge from face ring[k] to ring[k + 1]
 * (cyclically): the vertex other than v that both faces hold, which is the corner
 * before v in ring[k] and the corner after v in ring[k + 1]. Each ring starts so
 * that nbr[0] is v's neighbour of the smallest id.
 *
 * Work: three passes over the faces and one over each vertex's faces (quadratic
 * in its degree, 5 or 6 on an icosphere). Returns 0; -1 a face index out of range
 * (the wrapper checks them first), -2 out of memory, -3 a vertex without faces,
 * -4 a vertex whose faces do not close into one ring (not a closed oriented
 * 2-manifold). */
PB_API int pb_tile_rings(const int64_t *faces, int64_t m, int64_t nv, int64_t *offsets,
                         int64_t *ring, int64_t *nbr) {
    int64_t *fill = NULL, *after = NULL, *before = NULL, *slot_face = NULL;
    int status = 0;
    for (int64_t i = 0; i < 3 * m; i++)
        if (faces[i] < 0 || faces[i] >= nv) return -1;
    for (int64_t v = 0; v <= nv; v++) offsets[v] = 0;
    for (int64_t i = 0; i < 3 * m; i++) offsets[faces[i] + 1]++;
    for (int64_t v = 0; v < nv; v++) {
        if (offsets[v + 1] == 0) return -3;
        offsets[v + 1] += offsets[v];
    }
    fill = (int64_t *)malloc((size_t)(nv > 0 ? nv : 1) * sizeof(int64_t));
    after = (int64_t *)malloc((size_t)(m > 0 ? 3 * m : 1) * sizeof(int64_t));
    before = (int64_t *)malloc((size_t)(m > 0 ? 3 * m : 1) * sizeof(int64_t));
    slot_face = (int64_t *)malloc((size_t)(m > 0 ? 3 * m : 1) * sizeof(int64_t));
    if (!fill || !after || !before || !slot_face) {
        status = -2;
        goto done;
    }
    memcpy(fill, offsets, (size_t)nv * sizeof(int64_t));
    /* Each face's corner at v, in face order: the corner after v and the one before. */
    for (int64_t f = 0; f < m; f++) {
        for (int c = 0; c < 3; c++) {
            int64_t v = faces[3 * f + c];
            int64_t s = fill[v]++;
            after[s] = faces[3 * f + (c + 1) % 3];
            before[s] = faces[3 * f + (c + 2) % 3];
            slot_face[s] = f;
        }
    }
    for (int64_t v = 0; v < nv && status == 0; v++) {
        int64_t lo = offsets[v], n = offsets[v + 1] - lo;
        /* Start at the face whose corner before v is the smallest neighbour. */
        int64_t cur = lo;
        for (int64_t s = lo + 1; s < lo + n; s++)
            if (before[s] < before[cur]) cur = s;
        for (int64_t k = 0; k < n; k++) {
            ring[lo + k] = slot_face[cur];
            nbr[lo + k] = before[cur];
            /* The next face counter-clockwise holds the half-edge v -> before[cur]. */
            int64_t next = -1;
            for (int64_t s = lo; s < lo + n; s++)
                if (after[s] == before[cur]) {
                    if (next >= 0) { /* two faces on one half-edge */
                        status = -4;
                        break;
                    }
                    next = s;
                }
            if (status != 0) break;
            if (next < 0) {
                status = -4;
                break;
            }
            cur = next;
        }
        /* The walk must come back to where it started, having seen each face once. */
        if (status == 0 && slot_face[cur] != ring[lo]) status = -4;
        if (status == 0)
            for (int64_t a = lo; a < lo + n && status == 0; a++)
                for (int64_t b = a + 1; b < lo + n; b++)
                    if (ring[a] == ring[b]) {
                        status = -4;
                        break;
                    }
    }
done:
    free(fill);
    free(after);
    free(before);
    free(slot_face);
    return status;
}
