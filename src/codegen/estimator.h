/* The distance-coupled position estimate (eq:distance-coupled_position, docs/theory.md §3),
   written once in C99 (also valid C++): `dcoupling export` copies this text into the header it
   emits (dck_ -> <prefix>_, DCK_ -> <PREFIX>_), and the library compiles the same text in float
   and double for each dimension to state the header's accuracy (codegen/c_header.cpp). It expects
   dck_real and DCK_DIMENSION to be defined; no include guard (included once per instantiation). */

/* The estimator's tables: W and c of x = W d^2 + c, the anchors centred on their centroid. */
typedef struct {
  int anchors;                     /* p */
  const dck_real* weights;         /* W, DCK_DIMENSION x p, row-major; its rows sum to 0 */
  const dck_real* offset;          /* c */
  const dck_real* centroid;        /* the anchors' centroid */
  const dck_real* centred;         /* a_i - centroid, p x DCK_DIMENSION, row-major */
  const dck_real* centred_norms;   /* |a_i - centroid|^2 */
  int all_pairs;                   /* 1: every pair i < j; 0: the pairs below */
  int pairs;                       /* the pair list's length */
  const unsigned short* pair_list; /* pairs x 2 */
  dck_real pivot;                  /* L D L^T pivots <= pivot x trace(Gram): a degenerate subset */
} dck_estimator_tables;

/* x = c + sum_{i >= 1} W_i (d_i - d_0)(d_i + d_0): the rows of W sum to 0, so differences of
   squares that are never large squares cancelling. */
static inline void dck_estimate_with(const dck_estimator_tables* t, const dck_real* ranges, dck_real* position) {
  int r, i;
  for (r = 0; r < DCK_DIMENSION; ++r) {
    dck_real x = t->offset[r];
    for (i = 1; i < t->anchors; ++i)
      x += t->weights[r * t->anchors + i] * ((ranges[i] - ranges[0]) * (ranges[i] + ranges[0]));
    position[r] = x;
  }
}

/* The same estimator on the anchors heard (available[i] != 0): x = centroid - 1/2 G^-1 y with G
   the Gram matrix of the heard anchors (pairs) and y their weighted range differences
   (A^T A = 4 G), solved by L D L^T on the stack, no square root. Returns 0; 1 when fewer than
   DCK_DIMENSION + 1 anchors are heard; 2 when they are degenerate (collinear in 2-D, coplanar
   in 3-D, or close to it). On nonzero, position is unchanged. */
static inline int dck_estimate_available_with(const dck_estimator_tables* t, const dck_real* ranges,
                                              const unsigned char* available, dck_real* position) {
  dck_real mean[DCK_DIMENSION], gram[DCK_DIMENSION][DCK_DIMENSION], rhs[DCK_DIMENSION], e[DCK_DIMENSION];
  dck_real trace = 0, reference = 0, h;
  int heard = 0, i, j, r, c, k;
  for (i = 0; i < t->anchors; ++i) heard += available[i] != 0;
  if (heard < DCK_DIMENSION + 1) return 1;
  for (r = 0; r < DCK_DIMENSION; ++r) {
    mean[r] = rhs[r] = 0;
    for (c = 0; c < DCK_DIMENSION; ++c) gram[r][c] = 0;
  }
  if (t->all_pairs) {
    /* All pairs: G = q S about the heard anchors' mean, one pass per anchor (Laplacian q I - 1 1^T). */
    heard = 0;
    for (i = 0; i < t->anchors; ++i)
      if (available[i]) {
        if (heard++ == 0) reference = ranges[i];
        for (r = 0; r < DCK_DIMENSION; ++r) mean[r] += t->centred[i * DCK_DIMENSION + r];
      }
    for (r = 0; r < DCK_DIMENSION; ++r) mean[r] /= (dck_real)heard;
    for (i = 0; i < t->anchors; ++i)
      if (available[i]) {
        h = (ranges[i] - reference) * (ranges[i] + reference) - t->centred_norms[i];
        for (r = 0; r < DCK_DIMENSION; ++r) e[r] = t->centred[i * DCK_DIMENSION + r] - mean[r];
        for (r = 0; r < DCK_DIMENSION; ++r) {
          rhs[r] += e[r] * h;
          for (c = 0; c <= r; ++c) gram[r][c] += e[r] * e[c];
        }
      }
  } else {
    for (k = 0; k < t->pairs; ++k) {
      i = t->pair_list[2 * k];
      j = t->pair_list[2 * k + 1];
      if (available[i] && available[j]) {
        h = (ranges[i] - ranges[j]) * (ranges[i] + ranges[j]) - (t->centred_norms[i] - t->centred_norms[j]);
        for (r = 0; r < DCK_DIMENSION; ++r)
          e[r] = t->centred[i * DCK_DIMENSION + r] - t->centred[j * DCK_DIMENSION + r];
        for (r = 0; r < DCK_DIMENSION; ++r) {
          rhs[r] += e[r] * h;
          for (c = 0; c <= r; ++c) gram[r][c] += e[r] * e[c];
        }
      }
    }
  }
  /* G = L D L^T in place (L below the diagonal, D on it). */
  for (r = 0; r < DCK_DIMENSION; ++r) trace += gram[r][r];
  for (k = 0; k < DCK_DIMENSION; ++k) {
    for (c = 0; c < k; ++c) gram[k][k] -= gram[k][c] * gram[k][c] * gram[c][c];
    if (!(gram[k][k] > t->pivot * trace)) return 2;
    for (r = k + 1; r < DCK_DIMENSION; ++r) {
      for (c = 0; c < k; ++c) gram[r][k] -= gram[r][c] * gram[k][c] * gram[c][c];
      gram[r][k] /= gram[k][k];
    }
  }
  for (r = 0; r < DCK_DIMENSION; ++r)
    for (c = 0; c < r; ++c) rhs[r] -= gram[r][c] * rhs[c];
  for (r = 0; r < DCK_DIMENSION; ++r) rhs[r] /= gram[r][r];
  for (r = DCK_DIMENSION - 1; r >= 0; --r)
    for (c = r + 1; c < DCK_DIMENSION; ++c) rhs[r] -= gram[c][r] * rhs[c];
  for (r = 0; r < DCK_DIMENSION; ++r) position[r] = t->centroid[r] - (dck_real)0.5 * rhs[r];
  return 0;
}
